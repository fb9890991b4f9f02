// Data quality of a session's streams (session_quality table; issue 7 point 3's "effective rate
// and gaps"): frames, nominal and effective rate, gaps and the longest gap, from the timestamps.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "motion/core/session.h"

namespace ambulo::motion::clinical {

struct StreamQuality {
  std::string stream;             // "imu/<sensor>", "wifi", "audio", "skeleton", "hand"
  std::int64_t frames = 0;        // samples (IMU frames, scans, audio frames, camera frames)
  double nominal_rate_hz = 0.0;   // from the metadata; 0 when the format has none
  double effective_rate_hz = 0.0; // (frames - 1) / (t_last - t_first); 0 for < 2 frames
  int gaps = 0;                   // intervals longer than the gap threshold
  double longest_gap_s = 0.0;     // longest such interval (0 if none)
};

// Quality of one stream from its (non-decreasing) frame times. The gap threshold is
// gap_factor / nominal_rate_hz, or gap_factor × the median interval when the rate is unknown.
StreamQuality TimestampQuality(std::string stream, std::span<const double> t,
                               double nominal_rate_hz, double gap_factor = 1.5);

// Every stream of the session: each IMU, then wifi (scans), audio, skeleton (camera frames) and
// hand when present. Frames of streams with several rows per frame count distinct times.
std::vector<StreamQuality> SessionQuality(const Session& session);

}  // namespace ambulo::motion::clinical
