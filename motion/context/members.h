// The committee's members (thesis ch. 2 §III.2): kNN on time of day, kNN on Wi-Fi fingerprints,
// AdaBoost on audio features. Each is a plain struct (parameters + what training keeps) with a
// Train and a Predict function; Predict returns a MemberOutput that abstains when the window
// lacks the member's input. Class indices refer to the caller's (the committee's) class list.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "motion/context/trees.h"
#include "motion/context/types.h"
#include "motion/core/status.h"

namespace ambulo::motion::context {

// ---------------------------------------------------------------------------------------------
// Time of day. A point is the local time on the 24 h circle (so 23:59 is next to 00:01), plus the
// day of the week on the 7-day circle when enabled:
//   d = sqrt(CircularTimeDistanceS² + (day_weight_s · CircularDayDistance)²).
struct TimeKnnParams {
  int k = 15;
  bool use_day_of_week = false;
  double day_weight_s = 3.0 * 3600.0;  // one day of week apart counts like 3 h apart
  bool balanced = false;               // vote weight 1/n_class instead of 1
};

struct TimeKnnModel {
  TimeKnnParams params;
  int num_classes = 0;
  std::vector<double> seconds;  // training points
  std::vector<int> days;
  std::vector<int> labels;
  std::vector<double> vote_weight;  // per class
  bool operator==(const TimeKnnModel&) const = default;
};

// FAILED_PRECONDITION without points; INVALID_ARGUMENT on mismatched sizes or bad labels.
StatusOr<TimeKnnModel> TrainTimeKnn(std::span<const TimeOfDay> times, std::span<const int> labels,
                                    int num_classes, const TimeKnnParams& params);
MemberOutput PredictTimeKnn(const TimeKnnModel& model, const ContextWindow& window);

// ---------------------------------------------------------------------------------------------
// Wi-Fi fingerprints (Torres-Sospedra et al., "Comprehensive analysis of distance and similarity
// measures for Wi-Fi fingerprinting indoor positioning systems", Expert Systems with
// Applications 42(23):9263–9278, 2015). The vocabulary is the BSSIDs heard in training; an access
// point not heard gets `floor_dbm`; BSSIDs unseen in training are ignored (access-point churn),
// and a scan with fewer than `min_known_aps` known BSSIDs abstains.
// Representations of a reading r (dBm, clamped to >= floor; p = r − floor >= 0):
//   kRaw          p                     (Euclidean on it = Euclidean on dBm with the floor)
//   kExponential  exp(p/α) / exp(−floor/α), α = 24
//   kPowed        (p / −floor)^β, β = e
enum class WifiRepresentation : std::uint8_t { kRaw = 0, kExponential = 1, kPowed = 2 };
// kSorensen: Σ|a−b| / Σ(a+b) (Bray–Curtis), the best performer in the paper with kPowed.
enum class WifiDistance : std::uint8_t { kEuclidean = 0, kManhattan = 1, kSorensen = 2 };

struct WifiKnnParams {
  int k = 3;
  WifiRepresentation representation = WifiRepresentation::kPowed;
  WifiDistance distance = WifiDistance::kSorensen;
  float floor_dbm = -100.0f;
  double beta = 2.718281828459045;
  double alpha = 24.0;
  int min_known_aps = 1;
  bool distance_weighted = true;  // vote weight 1 / (d + 1e-6) instead of 1
};

struct WifiKnnModel {
  WifiKnnParams params;
  int num_classes = 0;
  std::vector<std::string> bssids;  // sorted vocabulary
  std::vector<float> fingerprints;  // labels.size() × bssids.size(), represented
  std::vector<int> labels;
  bool operator==(const WifiKnnModel&) const = default;
};

float RepresentRssi(float rssi_dbm, const WifiKnnParams& params);
double FingerprintDistance(std::span<const float> a, std::span<const float> b, WifiDistance d);

// FAILED_PRECONDITION when no training scan hears any access point.
StatusOr<WifiKnnModel> TrainWifiKnn(std::span<const WifiScan> scans, std::span<const int> labels,
                                    int num_classes, const WifiKnnParams& params);
MemberOutput PredictWifiKnn(const WifiKnnModel& model, const ContextWindow& window);

// ---------------------------------------------------------------------------------------------
// AdaBoost (SAMME) on a named audio feature set: the thesis's four
// (peak_freq_hz, peak_energy, avg_power, total_energy) or any other (e.g. mfcc0_mean … mfcc12_std).
// The model records the names it was trained on; AudioColumns maps a data set's names onto them.
struct AudioBoostModel {
  std::vector<std::string> feature_names;
  BoostModel boost;
  bool operator==(const AudioBoostModel&) const = default;
};

// `rows` holds labels.size() × names.size() finite values.
StatusOr<AudioBoostModel> TrainAudioBoost(const std::vector<std::string>& names,
                                          std::span<const float> rows, std::span<const int> labels,
                                          int num_classes, const BoostParams& params,
                                          std::uint64_t seed);
// For each model feature, its column in `data_names`. FAILED_PRECONDITION naming the missing
// features when the data lacks any (a model trained on other feature names).
StatusOr<std::vector<int>> AudioColumns(const AudioBoostModel& model,
                                        const std::vector<std::string>& data_names);
MemberOutput PredictAudioBoost(const AudioBoostModel& model, const std::vector<int>& columns,
                               const ContextWindow& window);

}  // namespace ambulo::motion::context
