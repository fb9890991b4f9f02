// Inputs and per-member outputs of context classification (thesis ch. 2 §III.2, Fig. 2.3).
//
// A *window* is a span of one session (typically 60 s) with whatever context observations fell
// into it: the local time of day, one aggregated Wi-Fi scan and one audio feature vector. Each is
// optional; a member whose input is missing abstains. Plain values, no I/O.
#pragma once

#include <optional>
#include <span>
#include <string>
#include <vector>

#include "motion/core/session.h"
#include "motion/core/status.h"

namespace ambulo::motion::context {

inline constexpr double kSecondsPerDay = 86400.0;
// The label a committee returns when no member is confident (or all abstain).
inline constexpr const char* kUnknownContext = "unknown";

// Local time of the window's midpoint.
struct TimeOfDay {
  double seconds_of_day = 0.0;  // [0, 86400), local time
  int day_of_week = -1;         // 0 = Monday … 6 = Sunday; -1 = unknown
};

// Shortest distance between two times of day on the 24 h circle, in s, in [0, 43200]:
// 23:59 and 00:01 are 120 s apart. Inputs outside [0, 86400) are wrapped.
double CircularTimeDistanceS(double a_s, double b_s);
// Shortest distance between two days of the week on the 7-day circle, in days, in [0, 3].
int CircularDayDistance(int a, int b);

// One access point in an aggregated scan.
struct WifiReading {
  std::string bssid;  // lower case "aa:bb:cc:dd:ee:ff"; any unique string works
  float rssi_dbm = 0.0f;
  bool operator==(const WifiReading&) const = default;
};
// One fingerprint: each BSSID at most once. Sorted by BSSID when built by AggregateScans.
using WifiScan = std::vector<WifiReading>;

// Averages the scans in `observations` (rows with equal `t` form one scan) into one fingerprint:
// the mean dBm of each BSSID over the scans that heard it. INVALID_ARGUMENT on a BSSID repeated
// within one scan, an empty BSSID or a non-finite RSSI. An empty input gives an empty scan.
StatusOr<WifiScan> AggregateScans(std::span<const WifiObservation> observations);

// Checks one fingerprint: no duplicate or empty BSSID, finite RSSI in [-200, 50] dBm.
Status ValidateScan(const WifiScan& scan);

struct ContextWindow {
  double start_s = 0.0;  // s since session start
  double end_s = 0.0;
  std::optional<TimeOfDay> time;
  std::optional<WifiScan> wifi;            // present but empty = a scan that heard nothing
  std::optional<std::vector<float>> audio;  // one value per ContextData::audio_names entry
};

// A labelled (or unlabelled) sequence of windows. Windows of one session are in time order;
// `sequence` (e.g. a session index) separates sessions so that smoothing never crosses them.
struct ContextData {
  std::vector<std::string> audio_names;  // feature names of every window's `audio`
  std::vector<ContextWindow> windows;
  std::vector<std::string> labels;  // empty, or one context per window
  std::vector<int> sequence;        // empty (one sequence), or one id per window
};

// Checks shapes and values: audio vectors have audio_names.size() finite values, scans are valid,
// labels/sequence sizes match, windows of a sequence are in time order. The message names the
// window index and the offending feature.
Status ValidateContextData(const ContextData& data);

// What one member says about one window.
struct MemberOutput {
  bool abstained = true;
  std::string reason;              // why it abstained ("no Wi-Fi scan", "no known access point")
  std::vector<double> posterior;   // one per class (model class order), sums to 1 when voting
  int Vote() const;                // argmax of posterior, -1 when abstained
  double Confidence() const;       // max posterior, 0 when abstained
};

}  // namespace ambulo::motion::context
