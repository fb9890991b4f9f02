// Context-guided activity models (thesis ch. 2 §II, Fig. 2.4, Tables 2.1 and 2.2).
//
// A scenario maps each context (a place such as "home" or "gym") to the subset of activities that
// can happen there. The activity model keeps one hybrid tree per context, trained on that subset
// only, next to the universal tree over all classes. At classification time the context decision
// picks the tree (hard mode) or the context posterior mixes the trees' posteriors (soft mode):
//
//   hard:  P(a | x) = P_{c*}(a | x),          c* = argmax_c P(c)
//   soft:  P(a | x) = Σ_c P(c) · P_c(a | x)    (P_c is zero outside the activities of c)
//
// so that in soft mode a wrong but uncertain context decision still leaves probability on the
// activity models of the other contexts. Posterior mass on a context that the scenario does not
// name goes to the universal tree (it is the model "without context").
//
// Pure values; no I/O.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "motion/core/status.h"

namespace ambulo::motion::activity {

struct ScenarioContext {
  std::string name;                     // context vocabulary name (session-format.md)
  std::vector<std::string> activities;  // the activities that can happen in this context
  bool operator==(const ScenarioContext&) const = default;
};

struct Scenario {
  std::string name;
  std::vector<ScenarioContext> contexts;
  // For evaluation on data without context labels (DSADS): the context a recording of each
  // activity is assumed to have been made in. Pairs (activity, context).
  std::vector<std::pair<std::string, std::string>> primary;
  bool operator==(const Scenario&) const = default;

  const ScenarioContext* Find(std::string_view context) const;
  // The context of `activity` for simulation: its `primary` entry, else the first context
  // that lists it; "" when none does.
  std::string PrimaryContext(std::string_view activity) const;
};

// Table 2.2 of the thesis: 13 activities in 8 contexts (home lab cafeteria outdoors class bus gym
// library), in the session vocabulary (walking_around, sitting_straight, ...).
Scenario ThesisScenario();

// A scenario over the 19 DSADS activities, in the spirit of Table 2.1 (the thesis's data are not
// public): home (postures), hallway (elevators and stairs), outdoors (parking lot, ball games),
// gym (the exercise machines). Activities appear in more than one context, as in Table 2.2.
Scenario DsadsScenario();

// "thesis" | "dsads" | "none" → the built-in; "" → none.
StatusOr<Scenario> ScenarioByName(std::string_view name);

// The built-in scenario that covers every class (thesis first, then DSADS), or none.
std::optional<Scenario> DefaultScenarioFor(std::span<const std::string> class_names);

// How a context posterior is used.
enum class ContextMode : std::uint8_t { kNone = 0, kHard = 1, kSoft = 2 };
std::string_view ContextModeName(ContextMode mode);  // "none", "hard", "soft"
// "hard" | "soft" | "none"; InvalidArgument otherwise.
StatusOr<ContextMode> ParseContextMode(std::string_view name);

// A context posterior over an interval of session time (from the context service).
struct ContextEstimate {
  double start_s = 0;
  double end_s = 0;
  std::vector<std::pair<std::string, double>> posterior;  // (context, probability)
};

// For each window [start_s[i], end_s[i]) the index into `estimates` of the estimate that overlaps
// it most (ties: the earlier one in `estimates`), or −1 when none overlaps. O((W + E) log E).
std::vector<int> MatchContexts(std::span<const double> start_s, std::span<const double> end_s,
                               std::span<const ContextEstimate> estimates);

// Checks an estimate: a non-empty posterior of finite, non-negative probabilities with a
// positive sum, distinct non-empty names, start < end. InvalidArgument naming `field`.
Status ValidateContextEstimate(const ContextEstimate& e, const std::string& field);

// Simulated context classifier for evaluations: logits z_k = μ·[k = true] + N(0, 1) and the
// Bayes posterior softmax(μ·z). `Calibrate` picks μ so that argmax is right with probability
// `accuracy` among `num_contexts` contexts (accuracy ≥ 1 → exact one-hot decisions).
class SimulatedContext {
 public:
  SimulatedContext(int num_contexts, double accuracy, std::uint64_t seed);
  double mu() const { return mu_; }
  // Fills `posterior` (num_contexts values) for a window whose true context is `truth`.
  void Draw(int truth, std::span<double> posterior);

 private:
  double NextGaussian();
  int num_contexts_;
  double accuracy_;
  double mu_ = 0;
  std::uint64_t state_;
};

}  // namespace ambulo::motion::activity
