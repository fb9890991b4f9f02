#include "motion/context/members.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <utility>

namespace ambulo::motion::context {

namespace {

Status CheckLabels(std::size_t n, std::span<const int> labels, int num_classes, const char* what) {
  if (labels.size() != n) {
    return InvalidArgument(std::string(what) + ": " + std::to_string(labels.size()) +
                           " labels for " + std::to_string(n) + " points");
  }
  for (int y : labels) {
    if (y < 0 || y >= num_classes) {
      return InvalidArgument(std::string(what) + ": label " + std::to_string(y) + " out of range");
    }
  }
  if (n == 0) return FailedPrecondition(std::string(what) + ": no training points");
  return Status::Ok();
}

// Votes of the k nearest (distance, index) pairs, normalised with a small floor so that no class
// is impossible (the committee multiplies and averages these).
std::vector<double> KnnPosterior(std::vector<std::pair<double, int>>& dist, int k,
                                 std::span<const int> labels, int num_classes,
                                 const std::vector<double>* class_weight, bool distance_weighted) {
  const std::size_t kk = std::min<std::size_t>(std::max(k, 1), dist.size());
  std::partial_sort(dist.begin(), dist.begin() + static_cast<std::ptrdiff_t>(kk), dist.end());
  std::vector<double> p(num_classes, 0.0);
  for (std::size_t i = 0; i < kk; ++i) {
    const int c = labels[dist[i].second];
    double w = distance_weighted ? 1.0 / (dist[i].first + 1e-6) : 1.0;
    if (class_weight) w *= (*class_weight)[c];
    p[c] += w;
  }
  double total = std::accumulate(p.begin(), p.end(), 0.0);
  const double eps = 1e-3 * total / num_classes;
  total = 0;
  for (double& v : p) total += (v += eps);
  for (double& v : p) v /= total;
  return p;
}

MemberOutput Abstain(std::string reason) {
  MemberOutput out;
  out.abstained = true;
  out.reason = std::move(reason);
  return out;
}

}  // namespace

// ------------------------------------------------------------------------------- time of day

StatusOr<TimeKnnModel> TrainTimeKnn(std::span<const TimeOfDay> times, std::span<const int> labels,
                                    int num_classes, const TimeKnnParams& params) {
  AMBULO_RETURN_IF_ERROR(CheckLabels(times.size(), labels, num_classes, "time kNN"));
  TimeKnnModel m;
  m.params = params;
  m.num_classes = num_classes;
  for (const TimeOfDay& t : times) {
    m.seconds.push_back(t.seconds_of_day);
    m.days.push_back(t.day_of_week);
  }
  m.labels.assign(labels.begin(), labels.end());
  std::vector<double> counts(num_classes, 0.0);
  for (int y : labels) counts[y] += 1;
  m.vote_weight.assign(num_classes, 1.0);
  if (params.balanced) {
    for (int c = 0; c < num_classes; ++c) {
      m.vote_weight[c] = counts[c] > 0 ? static_cast<double>(labels.size()) / counts[c] : 0.0;
    }
  }
  return m;
}

MemberOutput PredictTimeKnn(const TimeKnnModel& model, const ContextWindow& window) {
  if (!window.time) return Abstain("no time of day");
  if (model.labels.empty()) return Abstain("untrained");
  const TimeOfDay& q = *window.time;
  std::vector<std::pair<double, int>> dist(model.labels.size());
  for (std::size_t i = 0; i < model.labels.size(); ++i) {
    double d = CircularTimeDistanceS(q.seconds_of_day, model.seconds[i]);
    if (model.params.use_day_of_week && q.day_of_week >= 0 && model.days[i] >= 0) {
      const double dd = model.params.day_weight_s * CircularDayDistance(q.day_of_week, model.days[i]);
      d = std::sqrt(d * d + dd * dd);
    }
    dist[i] = {d, static_cast<int>(i)};
  }
  MemberOutput out;
  out.abstained = false;
  out.posterior = KnnPosterior(dist, model.params.k, model.labels, model.num_classes,
                               &model.vote_weight, false);
  return out;
}

// ------------------------------------------------------------------------------------ Wi-Fi

float RepresentRssi(float rssi_dbm, const WifiKnnParams& params) {
  const double floor = params.floor_dbm;
  const double p = std::max(0.0, static_cast<double>(rssi_dbm) - floor);
  switch (params.representation) {
    case WifiRepresentation::kRaw:
      return static_cast<float>(p);
    case WifiRepresentation::kExponential:
      return static_cast<float>(std::exp(p / params.alpha) / std::exp(-floor / params.alpha));
    case WifiRepresentation::kPowed:
      return static_cast<float>(std::pow(p / -floor, params.beta));
  }
  return static_cast<float>(p);
}

double FingerprintDistance(std::span<const float> a, std::span<const float> b, WifiDistance d) {
  double acc = 0.0;
  double den = 0.0;
  switch (d) {
    case WifiDistance::kEuclidean:
      for (std::size_t i = 0; i < a.size(); ++i) {
        const double x = static_cast<double>(a[i]) - b[i];
        acc += x * x;
      }
      return std::sqrt(acc);
    case WifiDistance::kManhattan:
      for (std::size_t i = 0; i < a.size(); ++i) acc += std::fabs(static_cast<double>(a[i]) - b[i]);
      return acc;
    case WifiDistance::kSorensen:
      for (std::size_t i = 0; i < a.size(); ++i) {
        acc += std::fabs(static_cast<double>(a[i]) - b[i]);
        den += static_cast<double>(a[i]) + b[i];
      }
      return den > 0 ? acc / den : 0.0;
  }
  return acc;
}

StatusOr<WifiKnnModel> TrainWifiKnn(std::span<const WifiScan> scans, std::span<const int> labels,
                                    int num_classes, const WifiKnnParams& params) {
  AMBULO_RETURN_IF_ERROR(CheckLabels(scans.size(), labels, num_classes, "Wi-Fi kNN"));
  if (!(params.floor_dbm < 0.0f)) return InvalidArgument("Wi-Fi kNN: floor_dbm must be negative");
  WifiKnnModel m;
  m.params = params;
  m.num_classes = num_classes;
  for (const WifiScan& s : scans) {
    AMBULO_RETURN_IF_ERROR(ValidateScan(s));
    for (const WifiReading& r : s) m.bssids.push_back(r.bssid);
  }
  std::sort(m.bssids.begin(), m.bssids.end());
  m.bssids.erase(std::unique(m.bssids.begin(), m.bssids.end()), m.bssids.end());
  if (m.bssids.empty()) {
    return FailedPrecondition("Wi-Fi kNN: no training scan heard any access point");
  }
  const std::size_t v = m.bssids.size();
  const float empty = RepresentRssi(params.floor_dbm, params);
  m.fingerprints.assign(scans.size() * v, empty);
  for (std::size_t i = 0; i < scans.size(); ++i) {
    for (const WifiReading& r : scans[i]) {
      auto it = std::lower_bound(m.bssids.begin(), m.bssids.end(), r.bssid);
      m.fingerprints[i * v + static_cast<std::size_t>(it - m.bssids.begin())] =
          RepresentRssi(r.rssi_dbm, params);
    }
  }
  m.labels.assign(labels.begin(), labels.end());
  return m;
}

MemberOutput PredictWifiKnn(const WifiKnnModel& model, const ContextWindow& window) {
  if (!window.wifi) return Abstain("no Wi-Fi scan");
  if (window.wifi->empty()) return Abstain("empty Wi-Fi scan");
  if (model.labels.empty()) return Abstain("untrained");
  const std::size_t v = model.bssids.size();
  std::vector<float> q(v, RepresentRssi(model.params.floor_dbm, model.params));
  int known = 0;
  for (const WifiReading& r : *window.wifi) {
    auto it = std::lower_bound(model.bssids.begin(), model.bssids.end(), r.bssid);
    if (it == model.bssids.end() || *it != r.bssid) continue;  // unseen in training: churn
    q[static_cast<std::size_t>(it - model.bssids.begin())] = RepresentRssi(r.rssi_dbm, model.params);
    ++known;
  }
  if (known < std::max(model.params.min_known_aps, 1)) return Abstain("no known access point");
  std::vector<std::pair<double, int>> dist(model.labels.size());
  for (std::size_t i = 0; i < model.labels.size(); ++i) {
    dist[i] = {FingerprintDistance(q, std::span<const float>(model.fingerprints.data() + i * v, v),
                                   model.params.distance),
               static_cast<int>(i)};
  }
  MemberOutput out;
  out.abstained = false;
  out.posterior = KnnPosterior(dist, model.params.k, model.labels, model.num_classes, nullptr,
                               model.params.distance_weighted);
  return out;
}

// ------------------------------------------------------------------------------------ audio

StatusOr<AudioBoostModel> TrainAudioBoost(const std::vector<std::string>& names,
                                          std::span<const float> rows, std::span<const int> labels,
                                          int num_classes, const BoostParams& params,
                                          std::uint64_t seed) {
  if (names.empty()) return FailedPrecondition("audio AdaBoost: no feature names");
  AMBULO_RETURN_IF_ERROR(CheckLabels(rows.size() / names.size(), labels, num_classes,
                                     "audio AdaBoost"));
  if (rows.size() != labels.size() * names.size()) {
    return InvalidArgument("audio AdaBoost: feature matrix size does not match");
  }
  for (std::size_t i = 0; i < rows.size(); ++i) {
    if (!std::isfinite(rows[i])) {
      return InvalidArgument("audio AdaBoost: row " + std::to_string(i / names.size()) +
                             ": feature '" + names[i % names.size()] + "' is not finite");
    }
  }
  TrainingSet set;
  set.num_features = static_cast<int>(names.size());
  set.num_classes = num_classes;
  set.x.assign(rows.begin(), rows.end());
  set.y.assign(labels.begin(), labels.end());
  AudioBoostModel m;
  m.feature_names = names;
  AMBULO_ASSIGN_OR_RETURN(m.boost, FitSamme(set, params, seed));
  return m;
}

StatusOr<std::vector<int>> AudioColumns(const AudioBoostModel& model,
                                        const std::vector<std::string>& data_names) {
  std::vector<int> cols;
  std::string missing;
  for (const std::string& name : model.feature_names) {
    auto it = std::find(data_names.begin(), data_names.end(), name);
    if (it == data_names.end()) {
      missing += (missing.empty() ? "" : ", ") + name;
      continue;
    }
    cols.push_back(static_cast<int>(it - data_names.begin()));
  }
  if (!missing.empty()) {
    std::string have;
    for (const std::string& n : data_names) have += (have.empty() ? "" : ",") + n;
    return FailedPrecondition("audio model was trained on features the data lacks: " + missing +
                              " (data has: " + (have.empty() ? "none" : have) + ")");
  }
  return cols;
}

MemberOutput PredictAudioBoost(const AudioBoostModel& model, const std::vector<int>& columns,
                               const ContextWindow& window) {
  if (!window.audio) return Abstain("no audio features");
  if (model.boost.trees.empty()) return Abstain("untrained");
  std::vector<float> row(columns.size());
  for (std::size_t j = 0; j < columns.size(); ++j) {
    const std::size_t c = static_cast<std::size_t>(columns[j]);
    if (c >= window.audio->size() || !std::isfinite((*window.audio)[c])) {
      return Abstain("audio feature '" + model.feature_names[j] + "' missing");
    }
    row[j] = (*window.audio)[c];
  }
  MemberOutput out;
  out.abstained = false;
  out.posterior = model.boost.Posterior(row.data());
  return out;
}

}  // namespace ambulo::motion::context
