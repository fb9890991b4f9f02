// The context committee (thesis ch. 2 §III.2, Fig. 2.3): members trained separately, weighted by
// their validation accuracy (α ∝ accuracy), combined linearly; the context with the highest vote
// wins. Additions over the thesis, each switchable in CommitteeParams:
// - a probabilistic combination (α-weighted posteriors) and stacking (multinomial logistic
//   regression on the members' out-of-fold posteriors and abstention indicators);
// - members without input in a window abstain and the weights renormalise over the others;
// - per-user adaptation of α from a few labelled windows of that user (AdaptCommitteeWeights);
// - temporal smoothing: causal hysteresis, or an HMM (forward–backward) whose self-transition
//   probability exp(−Δt / mean_dwell_s) follows the time between windows;
// - `unknown` when nobody votes or the committee's confidence is below `unknown_below`.
//
// Validation is out-of-fold over contiguous time blocks, so that neighbouring minutes (which
// share time of day and Wi-Fi) never sit on both sides of a split.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "motion/context/members.h"
#include "motion/context/types.h"
#include "motion/core/status.h"

namespace ambulo::motion::context {

enum class MemberKind : std::uint8_t { kTime = 0, kWifi = 1, kAudio = 2 };
inline constexpr int kNumMembers = 3;
std::string_view MemberName(MemberKind kind);  // "time", "wifi", "audio"

enum class CombineRule : std::uint8_t { kWeightedVote = 0, kWeightedPosterior = 1, kStacking = 2 };
enum class Smoothing : std::uint8_t { kNone = 0, kHysteresis = 1, kHmm = 2 };
std::string_view CombineRuleName(CombineRule r);  // "vote", "posterior", "stacking"
std::string_view SmoothingName(Smoothing s);      // "none", "hysteresis", "hmm"
std::optional<CombineRule> ParseCombineRule(std::string_view s);
std::optional<Smoothing> ParseSmoothing(std::string_view s);

struct CommitteeParams {
  CombineRule rule = CombineRule::kWeightedVote;
  Smoothing smoothing = Smoothing::kNone;
  double unknown_below = 0.0;        // committee confidence in [0, 1] below which -> "unknown"
  double hysteresis_margin = 0.1;    // a challenger must lead by this posterior margin …
  int hysteresis_windows = 2;        // … for this many consecutive windows
  double reset_gap_s = 1800.0;       // a gap this long restarts smoothing (hysteresis and HMM)
  double hmm_mean_dwell_s = 1200.0;  // expected time in one context
  double hmm_emission_floor = 0.02;  // posteriors are floored before use as likelihoods
  int validation_folds = 3;          // contiguous time blocks for out-of-fold validation
  double adapt_prior_windows = 20.0; // AdaptCommitteeWeights: weight of the trained accuracy
  double stacking_l2 = 1e-3;
  int stacking_iterations = 400;
  bool stacking_balanced = true;     // class-balanced loss (macro-F1 oriented)
};

struct ContextParams {
  std::array<bool, kNumMembers> use{true, true, true};  // by MemberKind
  TimeKnnParams time;
  WifiKnnParams wifi;
  BoostParams audio;
  CommitteeParams committee;
  std::uint64_t seed = 1;
};

// Multinomial logistic regression: p = softmax(W [x; 1]).
struct StackingModel {
  int num_inputs = 0;
  int num_classes = 0;
  std::vector<double> weights;  // num_classes × (num_inputs + 1), row-major
  bool operator==(const StackingModel&) const = default;
};

struct ContextModel {
  ContextParams params;
  std::vector<std::string> classes;  // sorted
  std::vector<double> class_prior;   // training frequency per class
  std::optional<TimeKnnModel> time;
  std::optional<WifiKnnModel> wifi;
  std::optional<AudioBoostModel> audio;
  std::array<double, kNumMembers> alpha{};                // committee weights, sum 1 over members
  std::array<double, kNumMembers> validation_accuracy{};  // out-of-fold, on windows it voted on
  std::array<double, kNumMembers> validation_coverage{};  // share of windows it voted on
  StackingModel stacking;  // present when params.committee.rule == kStacking
  bool HasMember(MemberKind k) const;
};

// Trains the members on `data` (labels required), measures each member out of fold, sets α and
// (for kStacking) fits the stacker. FAILED_PRECONDITION when no member has training input.
StatusOr<ContextModel> TrainContextModel(const ContextData& data, const ContextParams& params);

struct ContextDecision {
  std::string context;  // a class or kUnknownContext
  int class_index = -1;
  double confidence = 0.0;
  std::vector<double> posterior;  // after combination and smoothing
  std::array<MemberOutput, kNumMembers> members;
  std::array<double, kNumMembers> weights{};  // α actually applied (0 for abstaining members)
};

// Classifies every window. INVALID_ARGUMENT for bad data (ValidateContextData), and
// FAILED_PRECONDITION when the model's audio member was trained on features the data lacks.
StatusOr<std::vector<ContextDecision>> ClassifyContext(const ContextModel& model,
                                                       const ContextData& data);

// Per-user adaptation: α_m ∝ (n_m·acc_m,user + n0·acc_m,model) / (n_m + n0) where acc_m,user is
// member m's accuracy on the user's labelled windows it voted on (n_m of them) and
// n0 = adapt_prior_windows. The members themselves are unchanged.
StatusOr<ContextModel> AdaptCommitteeWeights(ContextModel model, const ContextData& labelled);

struct SmoothedSequence {
  std::vector<std::vector<double>> posteriors;  // HMM: smoothed; otherwise the input
  std::vector<int> decisions;                   // class index per window, -1 = nobody voted
};

// Smoothing alone, on the per-window committee posteriors of one sequence (exposed for tests).
// `voted[i]` is false where no member voted: no decision without smoothing, held state with
// hysteresis, uniform emission (the HMM carries the neighbours' context over it).
SmoothedSequence SmoothPosteriors(const std::vector<std::vector<double>>& posteriors,
                                  const std::vector<double>& start_s,
                                  const std::vector<bool>& voted,
                                  const std::vector<double>& class_prior,
                                  const CommitteeParams& params);

}  // namespace ambulo::motion::context
