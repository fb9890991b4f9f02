#include "motion/context/committee.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <utility>

namespace ambulo::motion::context {

std::string_view MemberName(MemberKind kind) {
  switch (kind) {
    case MemberKind::kTime: return "time";
    case MemberKind::kWifi: return "wifi";
    case MemberKind::kAudio: return "audio";
  }
  return "?";
}

std::string_view CombineRuleName(CombineRule r) {
  switch (r) {
    case CombineRule::kWeightedVote: return "vote";
    case CombineRule::kWeightedPosterior: return "posterior";
    case CombineRule::kStacking: return "stacking";
  }
  return "?";
}

std::string_view SmoothingName(Smoothing s) {
  switch (s) {
    case Smoothing::kNone: return "none";
    case Smoothing::kHysteresis: return "hysteresis";
    case Smoothing::kHmm: return "hmm";
  }
  return "?";
}

std::optional<CombineRule> ParseCombineRule(std::string_view s) {
  for (CombineRule r : {CombineRule::kWeightedVote, CombineRule::kWeightedPosterior,
                        CombineRule::kStacking}) {
    if (s == CombineRuleName(r)) return r;
  }
  return std::nullopt;
}

std::optional<Smoothing> ParseSmoothing(std::string_view s) {
  for (Smoothing m : {Smoothing::kNone, Smoothing::kHysteresis, Smoothing::kHmm}) {
    if (s == SmoothingName(m)) return m;
  }
  return std::nullopt;
}

bool ContextModel::HasMember(MemberKind k) const {
  switch (k) {
    case MemberKind::kTime: return time.has_value();
    case MemberKind::kWifi: return wifi.has_value();
    case MemberKind::kAudio: return audio.has_value();
  }
  return false;
}

namespace {

using Outputs = std::array<MemberOutput, kNumMembers>;

int Idx(MemberKind k) { return static_cast<int>(k); }

struct Members {
  std::optional<TimeKnnModel> time;
  std::optional<WifiKnnModel> wifi;
  std::optional<AudioBoostModel> audio;
  std::string notes;  // why members are missing
};

// Trains each enabled member on the windows in `rows` that have its input.
Members TrainMembers(const ContextData& data, const std::vector<int>& y,
                     const std::vector<int>& rows, int num_classes, const ContextParams& p) {
  Members m;
  if (p.use[Idx(MemberKind::kTime)]) {
    std::vector<TimeOfDay> t;
    std::vector<int> l;
    for (int r : rows) {
      if (data.windows[r].time) {
        t.push_back(*data.windows[r].time);
        l.push_back(y[r]);
      }
    }
    auto model = TrainTimeKnn(t, l, num_classes, p.time);
    if (model.ok()) {
      m.time = std::move(model).value();
    } else {
      m.notes += "time: " + model.status().message() + "; ";
    }
  }
  if (p.use[Idx(MemberKind::kWifi)]) {
    std::vector<WifiScan> s;
    std::vector<int> l;
    for (int r : rows) {
      if (data.windows[r].wifi && !data.windows[r].wifi->empty()) {
        s.push_back(*data.windows[r].wifi);
        l.push_back(y[r]);
      }
    }
    auto model = TrainWifiKnn(s, l, num_classes, p.wifi);
    if (model.ok()) {
      m.wifi = std::move(model).value();
    } else {
      m.notes += "wifi: " + model.status().message() + "; ";
    }
  }
  if (p.use[Idx(MemberKind::kAudio)]) {
    std::vector<float> x;
    std::vector<int> l;
    for (int r : rows) {
      if (data.windows[r].audio) {
        x.insert(x.end(), data.windows[r].audio->begin(), data.windows[r].audio->end());
        l.push_back(y[r]);
      }
    }
    auto model = TrainAudioBoost(data.audio_names, x, l, num_classes, p.audio, p.seed);
    if (model.ok()) {
      m.audio = std::move(model).value();
    } else {
      m.notes += "audio: " + model.status().message() + "; ";
    }
  }
  return m;
}

Outputs RunMembers(const std::optional<TimeKnnModel>& time, const std::optional<WifiKnnModel>& wifi,
                   const std::optional<AudioBoostModel>& audio, const std::vector<int>& audio_cols,
                   const ContextWindow& w) {
  Outputs o;
  if (time) {
    o[Idx(MemberKind::kTime)] = PredictTimeKnn(*time, w);
  } else {
    o[Idx(MemberKind::kTime)].reason = "no time member";
  }
  if (wifi) {
    o[Idx(MemberKind::kWifi)] = PredictWifiKnn(*wifi, w);
  } else {
    o[Idx(MemberKind::kWifi)].reason = "no Wi-Fi member";
  }
  if (audio && !audio_cols.empty()) {
    o[Idx(MemberKind::kAudio)] = PredictAudioBoost(*audio, audio_cols, w);
  } else {
    o[Idx(MemberKind::kAudio)].reason = audio ? "no audio features" : "no audio member";
  }
  return o;
}

std::vector<double> StackingFeatures(const std::array<bool, kNumMembers>& has, const Outputs& o,
                                     int k) {
  std::vector<double> x;
  for (int m = 0; m < kNumMembers; ++m) {
    if (!has[m]) continue;
    const bool present = !o[m].abstained;
    x.push_back(present ? 1.0 : 0.0);
    for (int c = 0; c < k; ++c) x.push_back(present ? o[m].posterior[c] : 0.0);
  }
  return x;
}

std::vector<double> Softmax(const StackingModel& s, const std::vector<double>& x) {
  std::vector<double> z(s.num_classes);
  const int d = s.num_inputs + 1;
  for (int c = 0; c < s.num_classes; ++c) {
    double v = s.weights[c * d + s.num_inputs];
    for (int j = 0; j < s.num_inputs; ++j) v += s.weights[c * d + j] * x[j];
    z[c] = v;
  }
  const double mx = *std::max_element(z.begin(), z.end());
  double sum = 0;
  for (double& v : z) sum += (v = std::exp(v - mx));
  for (double& v : z) v /= sum;
  return z;
}

StackingModel FitStacking(const std::vector<std::vector<double>>& x, const std::vector<int>& y,
                          int k, const CommitteeParams& p) {
  StackingModel s;
  s.num_classes = k;
  s.num_inputs = x.empty() ? 0 : static_cast<int>(x[0].size());
  const int d = s.num_inputs + 1;
  s.weights.assign(static_cast<std::size_t>(k) * d, 0.0);
  if (x.empty()) return s;
  std::vector<double> counts(k, 0.0);
  for (int c : y) counts[c] += 1;
  std::vector<double> sw(y.size());
  double wsum = 0;
  for (std::size_t i = 0; i < y.size(); ++i) wsum += (sw[i] = p.stacking_balanced ? 1.0 / counts[y[i]] : 1.0);
  for (double& v : sw) v /= wsum;
  std::vector<double> grad(s.weights.size());
  // Gradient descent with step 1/L, L = ½·max‖[x; 1]‖² bounding the softmax loss curvature.
  double max_norm2 = 1.0;
  for (const std::vector<double>& xi : x) {
    double n2 = 1.0;
    for (double v : xi) n2 += v * v;
    max_norm2 = std::max(max_norm2, n2);
  }
  const double lr = 1.0 / (0.5 * max_norm2 + p.stacking_l2);
  for (int it = 0; it < p.stacking_iterations; ++it) {
    for (std::size_t j = 0; j < grad.size(); ++j) grad[j] = p.stacking_l2 * s.weights[j];
    for (std::size_t i = 0; i < x.size(); ++i) {
      std::vector<double> pr = Softmax(s, x[i]);
      for (int c = 0; c < k; ++c) {
        const double e = sw[i] * (pr[c] - (y[i] == c ? 1.0 : 0.0));
        for (int j = 0; j < s.num_inputs; ++j) grad[c * d + j] += e * x[i][j];
        grad[c * d + s.num_inputs] += e;
      }
    }
    for (std::size_t j = 0; j < grad.size(); ++j) s.weights[j] -= lr * grad[j];
  }
  return s;
}

// Combines member outputs into one posterior; returns false when no member voted.
bool Combine(const ContextModel& model, const Outputs& o, std::vector<double>& posterior,
             std::array<double, kNumMembers>& weights) {
  const int k = static_cast<int>(model.classes.size());
  posterior.assign(k, 0.0);
  weights.fill(0.0);
  double total = 0;
  for (int m = 0; m < kNumMembers; ++m) {
    if (!o[m].abstained) total += (weights[m] = model.alpha[m]);
  }
  bool any = false;
  for (int m = 0; m < kNumMembers; ++m) any = any || !o[m].abstained;
  if (!any) {
    std::fill(posterior.begin(), posterior.end(), 1.0 / k);
    return false;
  }
  if (model.params.committee.rule == CombineRule::kStacking && model.stacking.num_classes == k) {
    std::array<bool, kNumMembers> has{model.time.has_value(), model.wifi.has_value(),
                                      model.audio.has_value()};
    posterior = Softmax(model.stacking, StackingFeatures(has, o, k));
    return true;
  }
  if (total <= 0) {  // voting members all had zero weight: fall back to equal weights
    for (int m = 0; m < kNumMembers; ++m) {
      if (!o[m].abstained) total += (weights[m] = 1.0);
    }
  }
  for (int m = 0; m < kNumMembers; ++m) {
    if (o[m].abstained || weights[m] == 0) continue;
    const double w = weights[m] / total;
    if (model.params.committee.rule == CombineRule::kWeightedVote) {
      // Thesis: α-weighted votes; a 1 % share of the α-weighted posterior breaks ties.
      posterior[o[m].Vote()] += 0.99 * w;
      for (int c = 0; c < k; ++c) posterior[c] += 0.01 * w * o[m].posterior[c];
    } else {
      for (int c = 0; c < k; ++c) posterior[c] += w * o[m].posterior[c];
    }
  }
  return true;
}

int ArgMax(const std::vector<double>& v) {
  return static_cast<int>(std::max_element(v.begin(), v.end()) - v.begin());
}

std::vector<std::pair<int, int>> SequenceRanges(const ContextData& data) {
  std::vector<std::pair<int, int>> ranges;
  const int n = static_cast<int>(data.windows.size());
  int begin = 0;
  for (int i = 1; i <= n; ++i) {
    if (i == n || (!data.sequence.empty() && data.sequence[i] != data.sequence[i - 1])) {
      if (i > begin) ranges.emplace_back(begin, i);
      begin = i;
    }
  }
  return ranges;
}

}  // namespace

SmoothedSequence SmoothPosteriors(const std::vector<std::vector<double>>& posteriors,
                                  const std::vector<double>& start_s,
                                  const std::vector<bool>& voted,
                                  const std::vector<double>& class_prior,
                                  const CommitteeParams& params) {
  SmoothedSequence out;
  out.posteriors = posteriors;
  const std::size_t n = posteriors.size();
  out.decisions.assign(n, -1);
  if (n == 0) return out;
  const int k = static_cast<int>(posteriors[0].size());
  switch (params.smoothing) {
    case Smoothing::kNone:
      for (std::size_t i = 0; i < n; ++i) out.decisions[i] = voted[i] ? ArgMax(posteriors[i]) : -1;
      break;
    case Smoothing::kHysteresis: {
      int state = -1;
      int challenger = -1;
      int streak = 0;
      for (std::size_t i = 0; i < n; ++i) {
        if (i > 0 && start_s[i] - start_s[i - 1] > params.reset_gap_s) state = -1;
        if (voted[i]) {
          const int c = ArgMax(posteriors[i]);
          if (state < 0) {
            state = c;
            streak = 0;
          } else if (c != state && posteriors[i][c] - posteriors[i][state] >= params.hysteresis_margin) {
            streak = c == challenger ? streak + 1 : 1;
            challenger = c;
            if (streak >= params.hysteresis_windows) {
              state = c;
              streak = 0;
            }
          } else {
            streak = 0;
            challenger = -1;
          }
        }
        out.decisions[i] = state;
      }
      break;
    }
    case Smoothing::kHmm: {
      std::vector<double> prior = class_prior;
      if (static_cast<int>(prior.size()) != k) prior.assign(k, 1.0 / k);
      auto emission = [&](std::size_t i) {
        std::vector<double> e(k, 1.0);
        if (!voted[i]) return e;
        for (int c = 0; c < k; ++c) e[c] = std::max(posteriors[i][c], params.hmm_emission_floor);
        return e;
      };
      auto stay = [&](std::size_t i) {  // probability of staying between windows i−1 and i
        const double dt = std::max(0.0, start_s[i] - start_s[i - 1]);
        if (dt > params.reset_gap_s) return 0.0;
        return std::exp(-dt / std::max(params.hmm_mean_dwell_s, 1e-9));
      };
      // Transition A = s·I + (1 − s)·1πᵀ, applied in O(k).
      auto propagate = [&](const std::vector<double>& v, double s) {
        const double sum = std::accumulate(v.begin(), v.end(), 0.0);
        std::vector<double> r(k);
        for (int c = 0; c < k; ++c) r[c] = s * v[c] + (1 - s) * prior[c] * sum;
        return r;
      };
      auto back_propagate = [&](const std::vector<double>& v, double s) {
        double dot = 0;
        for (int c = 0; c < k; ++c) dot += prior[c] * v[c];
        std::vector<double> r(k);
        for (int c = 0; c < k; ++c) r[c] = s * v[c] + (1 - s) * dot;
        return r;
      };
      auto normalise = [](std::vector<double>& v) {
        const double s = std::accumulate(v.begin(), v.end(), 0.0);
        for (double& x : v) x /= s;
      };
      std::vector<std::vector<double>> fwd(n);
      for (std::size_t i = 0; i < n; ++i) {
        std::vector<double> pred = i == 0 ? prior : propagate(fwd[i - 1], stay(i));
        std::vector<double> e = emission(i);
        for (int c = 0; c < k; ++c) pred[c] *= e[c];
        normalise(pred);
        fwd[i] = std::move(pred);
      }
      std::vector<double> beta(k, 1.0);
      for (std::size_t ii = n; ii-- > 0;) {
        std::vector<double> g(k);
        for (int c = 0; c < k; ++c) g[c] = fwd[ii][c] * beta[c];
        normalise(g);
        out.posteriors[ii] = g;
        out.decisions[ii] = ArgMax(g);
        if (ii == 0) break;
        std::vector<double> e = emission(ii);
        for (int c = 0; c < k; ++c) e[c] *= beta[c];
        beta = back_propagate(e, stay(ii));
        normalise(beta);
      }
      break;
    }
  }
  return out;
}

StatusOr<ContextModel> TrainContextModel(const ContextData& data, const ContextParams& params) {
  AMBULO_RETURN_IF_ERROR(ValidateContextData(data));
  if (data.labels.empty() || data.windows.empty()) {
    return FailedPrecondition("context training: no labelled windows");
  }
  ContextModel model;
  model.params = params;
  model.classes = data.labels;
  std::sort(model.classes.begin(), model.classes.end());
  model.classes.erase(std::unique(model.classes.begin(), model.classes.end()), model.classes.end());
  const int k = static_cast<int>(model.classes.size());
  const int n = static_cast<int>(data.windows.size());
  std::vector<int> y(n);
  model.class_prior.assign(k, 0.0);
  for (int i = 0; i < n; ++i) {
    y[i] = static_cast<int>(std::lower_bound(model.classes.begin(), model.classes.end(),
                                             data.labels[i]) - model.classes.begin());
    model.class_prior[y[i]] += 1.0 / n;
  }

  // Out-of-fold member outputs. Folds are contiguous in time *per class*: each class's windows,
  // in order, are cut into `folds` blocks, so every fold holds every class while neighbouring
  // windows (same time of day, same access points) stay on one side.
  const int folds = std::clamp(params.committee.validation_folds, 2, std::max(2, n / 2));
  std::vector<int> fold_of(n, 0);
  {
    std::vector<std::vector<int>> by_class(k);
    for (int i = 0; i < n; ++i) by_class[y[i]].push_back(i);
    for (const std::vector<int>& rows : by_class) {
      for (std::size_t r = 0; r < rows.size(); ++r) {
        fold_of[rows[r]] = static_cast<int>(r * static_cast<std::size_t>(folds) / rows.size());
      }
    }
  }
  std::vector<Outputs> oof(n);
  for (int f = 0; f < folds; ++f) {
    std::vector<int> train_rows;
    std::vector<int> test_rows;
    for (int i = 0; i < n; ++i) (fold_of[i] == f ? test_rows : train_rows).push_back(i);
    if (test_rows.empty() || train_rows.empty()) continue;
    Members m = TrainMembers(data, y, train_rows, k, params);
    std::vector<int> cols;
    if (m.audio) {
      for (int j = 0; j < static_cast<int>(data.audio_names.size()); ++j) cols.push_back(j);
    }
    for (int i : test_rows) oof[i] = RunMembers(m.time, m.wifi, m.audio, cols, data.windows[i]);
  }

  Members final_members = TrainMembers(data, y, [&] {
    std::vector<int> all(n);
    std::iota(all.begin(), all.end(), 0);
    return all;
  }(), k, params);
  model.time = std::move(final_members.time);
  model.wifi = std::move(final_members.wifi);
  model.audio = std::move(final_members.audio);
  if (!model.time && !model.wifi && !model.audio) {
    return FailedPrecondition("context training: no member could be trained (" +
                              final_members.notes + ")");
  }

  double alpha_sum = 0;
  for (int m = 0; m < kNumMembers; ++m) {
    if (!model.HasMember(static_cast<MemberKind>(m))) continue;
    int voted = 0;
    int correct = 0;
    for (int i = 0; i < n; ++i) {
      if (oof[i][m].abstained) continue;
      ++voted;
      correct += oof[i][m].Vote() == y[i] ? 1 : 0;
    }
    model.validation_coverage[m] = static_cast<double>(voted) / n;
    model.validation_accuracy[m] = voted > 0 ? static_cast<double>(correct) / voted : 1.0 / k;
    alpha_sum += model.validation_accuracy[m];
  }
  for (int m = 0; m < kNumMembers; ++m) {
    model.alpha[m] = model.HasMember(static_cast<MemberKind>(m)) && alpha_sum > 0
                         ? model.validation_accuracy[m] / alpha_sum
                         : 0.0;
  }

  if (params.committee.rule == CombineRule::kStacking) {
    std::array<bool, kNumMembers> has{model.time.has_value(), model.wifi.has_value(),
                                      model.audio.has_value()};
    std::vector<std::vector<double>> x;
    std::vector<int> yy;
    for (int i = 0; i < n; ++i) {
      bool any = false;
      for (int m = 0; m < kNumMembers; ++m) any = any || (has[m] && !oof[i][m].abstained);
      if (!any) continue;
      x.push_back(StackingFeatures(has, oof[i], k));
      yy.push_back(y[i]);
    }
    model.stacking = FitStacking(x, yy, k, params.committee);
  }
  return model;
}

StatusOr<std::vector<ContextDecision>> ClassifyContext(const ContextModel& model,
                                                       const ContextData& data) {
  AMBULO_RETURN_IF_ERROR(ValidateContextData(data));
  if (model.classes.empty()) return FailedPrecondition("context model has no classes");
  std::vector<int> cols;
  if (model.audio && !data.audio_names.empty()) {
    AMBULO_ASSIGN_OR_RETURN(cols, AudioColumns(*model.audio, data.audio_names));
  }
  const std::size_t n = data.windows.size();
  std::vector<ContextDecision> out(n);
  std::vector<std::vector<double>> post(n);
  std::vector<bool> voted(n);
  for (std::size_t i = 0; i < n; ++i) {
    out[i].members = RunMembers(model.time, model.wifi, model.audio, cols, data.windows[i]);
    voted[i] = Combine(model, out[i].members, post[i], out[i].weights);
  }
  for (auto [lo, hi] : SequenceRanges(data)) {
    std::vector<std::vector<double>> p(post.begin() + lo, post.begin() + hi);
    std::vector<double> t;
    std::vector<bool> v(voted.begin() + lo, voted.begin() + hi);
    for (int i = lo; i < hi; ++i) t.push_back(data.windows[i].start_s);
    SmoothedSequence s = SmoothPosteriors(p, t, v, model.class_prior, model.params.committee);
    for (int i = lo; i < hi; ++i) {
      ContextDecision& d = out[i];
      d.posterior = std::move(s.posteriors[i - lo]);
      const int c = s.decisions[i - lo];
      d.confidence = c >= 0 ? d.posterior[c] : 0.0;
      if (c >= 0 && d.confidence >= model.params.committee.unknown_below) {
        d.class_index = c;
        d.context = model.classes[c];
      } else {
        d.class_index = -1;
        d.context = kUnknownContext;
      }
    }
  }
  return out;
}

StatusOr<ContextModel> AdaptCommitteeWeights(ContextModel model, const ContextData& labelled) {
  AMBULO_RETURN_IF_ERROR(ValidateContextData(labelled));
  if (labelled.labels.empty()) return FailedPrecondition("weight adaptation needs labelled windows");
  std::vector<int> cols;
  if (model.audio && !labelled.audio_names.empty()) {
    AMBULO_ASSIGN_OR_RETURN(cols, AudioColumns(*model.audio, labelled.audio_names));
  }
  std::array<int, kNumMembers> voted{};
  std::array<int, kNumMembers> correct{};
  for (std::size_t i = 0; i < labelled.windows.size(); ++i) {
    auto it = std::lower_bound(model.classes.begin(), model.classes.end(), labelled.labels[i]);
    const int y = it != model.classes.end() && *it == labelled.labels[i]
                      ? static_cast<int>(it - model.classes.begin())
                      : -1;  // a context the model does not know: every vote is wrong
    Outputs o = RunMembers(model.time, model.wifi, model.audio, cols, labelled.windows[i]);
    for (int m = 0; m < kNumMembers; ++m) {
      if (o[m].abstained) continue;
      ++voted[m];
      correct[m] += o[m].Vote() == y ? 1 : 0;
    }
  }
  const double n0 = std::max(model.params.committee.adapt_prior_windows, 0.0);
  double sum = 0;
  std::array<double, kNumMembers> acc{};
  for (int m = 0; m < kNumMembers; ++m) {
    if (!model.HasMember(static_cast<MemberKind>(m))) continue;
    const double denom = voted[m] + n0;
    acc[m] = denom > 0 ? (correct[m] + n0 * model.validation_accuracy[m]) / denom
                       : model.validation_accuracy[m];
    sum += acc[m];
  }
  for (int m = 0; m < kNumMembers; ++m) model.alpha[m] = sum > 0 ? acc[m] / sum : 0.0;
  return model;
}

}  // namespace ambulo::motion::context
