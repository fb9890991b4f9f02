#include "motion/context/windows.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>

namespace ambulo::motion::context {

namespace {

std::string Num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.6g", v);
  return buf;
}

}  // namespace

Status ValidateContextStreams(std::span<const WifiObservation> wifi, const AudioFeatures* audio,
                              const std::string& what) {
  for (std::size_t i = 0; i < wifi.size(); ++i) {
    const WifiObservation& o = wifi[i];
    const std::string row = what + ".wifi row " + std::to_string(i);
    if (!std::isfinite(o.t)) return InvalidArgument(row + ": t is not finite");
    if (i > 0 && o.t < wifi[i - 1].t) {
      return InvalidArgument(row + ": t " + Num(o.t) + " s goes back in time (previous " +
                             Num(wifi[i - 1].t) + " s)");
    }
    if (o.bssid.empty()) return InvalidArgument(row + " (t = " + Num(o.t) + " s): empty BSSID");
    if (!std::isfinite(o.rssi_dbm)) {
      return InvalidArgument(row + " (t = " + Num(o.t) + " s): rssi_dbm is not finite");
    }
  }
  if (audio == nullptr) return Status::Ok();
  const std::size_t nf = audio->names.size();
  if (nf == 0 && !audio->t.empty()) {
    return InvalidArgument(what + ".audio: rows without feature names");
  }
  std::set<std::string> seen;
  for (const std::string& name : audio->names) {
    if (name.empty()) return InvalidArgument(what + ".audio: empty feature name");
    if (!seen.insert(name).second) {
      return InvalidArgument(what + ".audio: feature '" + name + "' named twice");
    }
  }
  if (audio->values.size() != audio->t.size() * nf) {
    return InvalidArgument(what + ".audio: " + std::to_string(audio->values.size()) +
                           " values for " + std::to_string(audio->t.size()) + " rows x " +
                           std::to_string(nf) + " features");
  }
  for (std::size_t r = 0; r < audio->t.size(); ++r) {
    const std::string row = what + ".audio row " + std::to_string(r);
    if (!std::isfinite(audio->t[r])) return InvalidArgument(row + ": t is not finite");
    if (r > 0 && audio->t[r] < audio->t[r - 1]) {
      return InvalidArgument(row + ": t " + Num(audio->t[r]) + " s goes back in time");
    }
    for (std::size_t j = 0; j < nf; ++j) {
      if (!std::isfinite(audio->values[r * nf + j])) {
        return InvalidArgument(row + " (t = " + Num(audio->t[r]) + " s): feature '" +
                               audio->names[j] + "' is missing (not a finite number)");
      }
    }
  }
  return Status::Ok();
}

Status GatherObservations(std::span<const WifiObservation> wifi, const AudioFeatures* audio,
                          ContextWindow& w) {
  auto lo = std::lower_bound(wifi.begin(), wifi.end(), w.start_s,
                             [](const WifiObservation& o, double t) { return o.t < t; });
  auto hi = std::lower_bound(lo, wifi.end(), w.end_s,
                             [](const WifiObservation& o, double t) { return o.t < t; });
  if (lo != hi) {
    AMBULO_ASSIGN_OR_RETURN(WifiScan scan, AggregateScans(std::span<const WifiObservation>(
                                               &*lo, static_cast<std::size_t>(hi - lo))));
    w.wifi = std::move(scan);
  }
  if (audio != nullptr) {
    const AudioFeatures& a = *audio;
    auto alo = std::lower_bound(a.t.begin(), a.t.end(), w.start_s);
    auto ahi = std::lower_bound(alo, a.t.end(), w.end_s);
    if (alo != ahi) {
      const std::size_t nf = a.names.size();
      std::vector<double> sum(nf, 0.0);
      for (auto it = alo; it != ahi; ++it) {
        const std::size_t r = static_cast<std::size_t>(it - a.t.begin());
        for (std::size_t j = 0; j < nf; ++j) sum[j] += a.values[r * nf + j];
      }
      std::vector<float> mean(nf);
      for (std::size_t j = 0; j < nf; ++j) {
        mean[j] = static_cast<float>(sum[j] / static_cast<double>(ahi - alo));
      }
      w.audio = std::move(mean);
    }
  }
  return Status::Ok();
}

std::vector<std::pair<double, double>> CutSpan(double start_s, double end_s, double window_s) {
  const double window = window_s > 0 ? window_s : 60.0;
  const int pieces = std::max(1, static_cast<int>(std::ceil((end_s - start_s) / window - 1e-9)));
  std::vector<std::pair<double, double>> out;
  out.reserve(static_cast<std::size_t>(pieces));
  for (int p = 0; p < pieces; ++p) {
    const double a = start_s + p * window;
    double b = std::min(end_s, a + window);
    if (b <= a) b = a + 1e-3;
    out.emplace_back(a, b);
  }
  return out;
}

namespace {

Status AppendWindow(const Session& s, int sequence, double a, double b, const LocalTimeFn& time_of,
                    const std::string* label, ContextData& out) {
  ContextWindow w;
  w.start_s = a;
  w.end_s = b;
  if (time_of) w.time = time_of(0.5 * (w.start_s + w.end_s));
  const AudioFeatures* audio = s.audio ? &*s.audio : nullptr;
  Status st = GatherObservations(s.wifi, audio, w);
  if (!st.ok()) return InvalidArgument("session " + s.meta.session_id + ": " + st.message());
  out.windows.push_back(std::move(w));
  if (label != nullptr) out.labels.push_back(*label);
  out.sequence.push_back(sequence);
  return Status::Ok();
}

}  // namespace

Status AppendLabelledWindows(const Session& s, int sequence, double window_s, bool labelled_only,
                             const LocalTimeFn& time_of, ContextData& out) {
  std::vector<Label> labels = s.labels;
  std::stable_sort(labels.begin(), labels.end(),
                   [](const Label& a, const Label& b) { return a.start < b.start; });
  for (const Label& l : labels) {
    if (l.context.empty() && labelled_only) continue;
    const std::string context = l.context.empty() ? std::string(kUnknownContext) : l.context;
    for (const auto& [a, b] : CutSpan(l.start, l.end, window_s)) {
      AMBULO_RETURN_IF_ERROR(AppendWindow(s, sequence, a, b, time_of, &context, out));
    }
  }
  return Status::Ok();
}

Status AppendSpanWindows(const Session& s, int sequence, double start_s, double end_s,
                         double window_s, const LocalTimeFn& time_of, ContextData& out) {
  for (const auto& [a, b] : CutSpan(start_s, end_s, window_s)) {
    AMBULO_RETURN_IF_ERROR(AppendWindow(s, sequence, a, b, time_of, nullptr, out));
  }
  return Status::Ok();
}

double ObservationsEnd(const Session& s) {
  double end = 0.0;
  if (!s.wifi.empty()) end = std::max(end, s.wifi.back().t);
  if (s.audio && !s.audio->t.empty()) end = std::max(end, s.audio->t.back());
  return end > 0.0 ? end + 1e-3 : end;
}

}  // namespace ambulo::motion::context
