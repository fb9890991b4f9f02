#include "clients/context/dataset.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <optional>
#include <span>

#include "motion/context/windows.h"
#include "storage/format/local_time.h"

namespace ambulo::cli::context {

using motion::StatusOr;
namespace mc = motion::context;

mc::TimeOfDay LocalTimeOfDay(double unix_s, const std::string& timezone) {
  const storage::format::LocalClock c = storage::format::LocalTimeAt(unix_s, timezone);
  return {c.seconds_of_day, c.day_of_week};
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
    mc::LocalTimeFn time_of;
    if (!sessions[si].synthetic_clock) {
      time_of = [t0, &s](double session_s) -> std::optional<mc::TimeOfDay> {
        return LocalTimeOfDay(t0 + session_s, s.meta.timezone);
      };
    }
    const std::size_t first = out.data.windows.size();
    AMBULO_RETURN_IF_ERROR(mc::AppendLabelledWindows(s, static_cast<int>(si), window,
                                                     options.labelled_only, time_of, out.data));
    for (std::size_t i = first; i < out.data.windows.size(); ++i) {
      out.origin.push_back({static_cast<int>(si), s.meta.patient_id, t0 + out.data.windows[i].start_s});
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
