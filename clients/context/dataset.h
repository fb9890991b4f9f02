// Sessions -> context windows: the bridge between the session format and motion::context.
#pragma once

#include <string>
#include <vector>

#include "clients/context/importers.h"
#include "motion/context/types.h"
#include "motion/core/status.h"

namespace ambulo::cli::context {

struct WindowOptions {
  double window_s = 60.0;  // labelled intervals are cut into windows of at most this length
  bool labelled_only = true;
};

// One window's provenance, parallel to ContextData::windows.
struct WindowOrigin {
  int session = 0;             // index into the input sessions
  std::string patient_id;
  double abs_start_s = 0.0;    // Unix time of the window start (orders windows across sessions)
};

struct WindowedData {
  motion::context::ContextData data;  // sequence = session index
  std::vector<WindowOrigin> origin;
};

// Cuts every session's labelled intervals with a non-empty context into windows and gathers each
// window's observations: local time of day at the window midpoint (from start_time and the
// IANA timezone; none for a synthetic clock), the mean fingerprint of the Wi-Fi scans in
// [start, end), the mean of the audio rows in [start, end). All sessions must share the audio
// feature names (FAILED_PRECONDITION otherwise). INVALID_ARGUMENT from duplicate BSSIDs in a scan.
motion::StatusOr<WindowedData> BuildWindows(const std::vector<ImportedSession>& sessions,
                                            const WindowOptions& options);

// Local time of a Unix time in an IANA zone (POSIX TZ + localtime_r; not thread-safe).
motion::context::TimeOfDay LocalTimeOfDay(double unix_s, const std::string& timezone);

// Subset of windows (in the given order), keeping sequence ids.
motion::context::ContextData Subset(const motion::context::ContextData& data,
                                    const std::vector<int>& rows);

}  // namespace ambulo::cli::context
