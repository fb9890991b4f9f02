#include "clients/context/dataset.h"

#include <time.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <span>

namespace ambulo::cli::context {

using motion::StatusOr;
namespace mc = motion::context;

mc::TimeOfDay LocalTimeOfDay(double unix_s, const std::string& timezone) {
  static std::string current;
  if (timezone != current) {
    setenv("TZ", timezone.empty() ? "UTC" : timezone.c_str(), 1);
    tzset();
    current = timezone;
  }
  const double whole = std::floor(unix_s);
  const time_t t = static_cast<time_t>(whole);
  struct tm tm {};
  localtime_r(&t, &tm);
  mc::TimeOfDay out;
  out.seconds_of_day = tm.tm_hour * 3600.0 + tm.tm_min * 60.0 + tm.tm_sec + (unix_s - whole);
  if (out.seconds_of_day >= mc::kSecondsPerDay) out.seconds_of_day = mc::kSecondsPerDay - 1e-6;
  out.day_of_week = (tm.tm_wday + 6) % 7;  // tm: 0 = Sunday; ours: 0 = Monday
  return out;
}

StatusOr<WindowedData> BuildWindows(const std::vector<ImportedSession>& sessions,
                                    const WindowOptions& options) {
  WindowedData out;
  bool have_names = false;
  for (const ImportedSession& s : sessions) {
    if (!s.session.audio) continue;
    if (!have_names) {
      out.data.audio_names = s.session.audio->names;
      have_names = true;
    } else if (s.session.audio->names != out.data.audio_names) {
      return motion::FailedPrecondition("session " + s.session.meta.session_id +
                                        ": audio feature names differ from the other sessions'");
    }
  }
  const double window = options.window_s > 0 ? options.window_s : 60.0;
  for (std::size_t si = 0; si < sessions.size(); ++si) {
    const motion::Session& s = sessions[si].session;
    const double t0 = static_cast<double>(s.meta.start_time_unix_us) * 1e-6;
    std::vector<motion::Label> labels = s.labels;
    std::stable_sort(labels.begin(), labels.end(),
                     [](const motion::Label& a, const motion::Label& b) { return a.start < b.start; });
    for (const motion::Label& l : labels) {
      if (l.context.empty() && options.labelled_only) continue;
      const int pieces = std::max(1, static_cast<int>(std::ceil((l.end - l.start) / window - 1e-9)));
      for (int p = 0; p < pieces; ++p) {
        mc::ContextWindow w;
        w.start_s = l.start + p * window;
        w.end_s = std::min(l.end, w.start_s + window);
        if (w.end_s <= w.start_s) w.end_s = w.start_s + 1e-3;
        if (!sessions[si].synthetic_clock) {
          w.time = LocalTimeOfDay(t0 + 0.5 * (w.start_s + w.end_s), s.meta.timezone);
        }
        auto lo = std::lower_bound(s.wifi.begin(), s.wifi.end(), w.start_s,
                                   [](const motion::WifiObservation& o, double t) { return o.t < t; });
        auto hi = std::lower_bound(lo, s.wifi.end(), w.end_s,
                                   [](const motion::WifiObservation& o, double t) { return o.t < t; });
        if (lo != hi) {
          auto scan = mc::AggregateScans(std::span<const motion::WifiObservation>(&*lo, static_cast<std::size_t>(hi - lo)));
          if (!scan.ok()) {
            return motion::InvalidArgument("session " + s.meta.session_id + ": " + scan.status().message());
          }
          w.wifi = std::move(scan).value();
        }
        if (s.audio) {
          const auto& a = *s.audio;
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
            for (std::size_t j = 0; j < nf; ++j) mean[j] = static_cast<float>(sum[j] / static_cast<double>(ahi - alo));
            w.audio = std::move(mean);
          }
        }
        out.data.windows.push_back(std::move(w));
        out.data.labels.push_back(l.context.empty() ? std::string(mc::kUnknownContext) : l.context);
        out.data.sequence.push_back(static_cast<int>(si));
        out.origin.push_back({static_cast<int>(si), s.meta.patient_id, t0 + l.start + p * window});
      }
    }
  }
  return out;
}

mc::ContextData Subset(const mc::ContextData& data, const std::vector<int>& rows) {
  mc::ContextData out;
  out.audio_names = data.audio_names;
  for (int r : rows) {
    out.windows.push_back(data.windows[r]);
    if (!data.labels.empty()) out.labels.push_back(data.labels[r]);
    if (!data.sequence.empty()) out.sequence.push_back(data.sequence[r]);
  }
  return out;
}

}  // namespace ambulo::cli::context
