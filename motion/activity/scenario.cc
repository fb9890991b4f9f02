#include "motion/activity/scenario.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <set>

#include "motion/activity/dsads.h"

namespace ambulo::motion::activity {
namespace {

double NormalPdf(double x) { return std::exp(-0.5 * x * x) / std::sqrt(2 * std::numbers::pi); }
double NormalCdf(double x) { return 0.5 * std::erfc(-x / std::numbers::sqrt2); }

// P(argmax is the true context) for logits μ·δ + N(0, 1) over k contexts.
double ArgmaxAccuracy(double mu, int k) {
  const double lo = mu - 8.0, hi = mu + 8.0;
  const int steps = 1600;
  const double h = (hi - lo) / steps;
  double sum = 0;
  for (int i = 0; i <= steps; ++i) {
    const double x = lo + h * i;
    const double w = (i == 0 || i == steps) ? 0.5 : 1.0;
    sum += w * NormalPdf(x - mu) * std::pow(NormalCdf(x), k - 1);
  }
  return sum * h;
}

}  // namespace

const ScenarioContext* Scenario::Find(std::string_view context) const {
  for (const ScenarioContext& c : contexts) {
    if (c.name == context) return &c;
  }
  return nullptr;
}

std::string Scenario::PrimaryContext(std::string_view activity) const {
  for (const auto& [a, c] : primary) {
    if (a == activity) return c;
  }
  for (const ScenarioContext& c : contexts) {
    if (std::find(c.activities.begin(), c.activities.end(), activity) != c.activities.end()) {
      return c.name;
    }
  }
  return "";
}

Scenario ThesisScenario() {
  Scenario s;
  s.name = "thesis_table_2_2";
  s.contexts = {
      {"home", {"walking_around", "sitting_straight", "sitting_slouch", "eating", "sleeping"}},
      {"lab", {"walking_around", "sitting_straight", "writing", "typing"}},
      {"cafeteria", {"walking_around", "sitting_straight", "standing", "eating"}},
      {"outdoors",
       {"walking_normal", "walking_upstairs", "walking_downstairs", "sitting_straight", "standing",
        "running"}},
      {"class", {"walking_around", "sitting_straight", "writing"}},
      {"bus", {"sitting_straight", "standing"}},
      {"gym", {"walking_normal", "running", "cycling"}},
      {"library", {"walking_around", "sitting_straight", "standing", "writing"}},
  };
  return s;
}

Scenario DsadsScenario() {
  const auto& n = DsadsActivityNames();
  auto name = [&](int id) { return std::string(n[static_cast<std::size_t>(id - 1)]); };
  Scenario s;
  s.name = "dsads";
  // ids: 1 sitting, 2 standing, 3/4 lying, 5/6 stairs, 7/8 elevator, 9 parking lot,
  // 10/11 treadmill walking, 12 running, 13 stepper, 14 cross trainer, 15/16 cycling,
  // 17 rowing, 18 jumping, 19 basketball.
  s.contexts = {
      {"home", {name(1), name(2), name(3), name(4), name(5), name(6)}},
      {"hallway", {name(2), name(5), name(6), name(7), name(8)}},
      {"outdoors", {name(1), name(2), name(9), name(18), name(19)}},
      {"gym",
       {name(1), name(2), name(10), name(11), name(12), name(13), name(14), name(15), name(16),
        name(17), name(18)}},
  };
  s.primary = {{name(1), "home"},     {name(2), "home"},     {name(3), "home"},
               {name(4), "home"},     {name(5), "hallway"},  {name(6), "hallway"},
               {name(7), "hallway"},  {name(8), "hallway"},  {name(9), "outdoors"},
               {name(10), "gym"},     {name(11), "gym"},     {name(12), "gym"},
               {name(13), "gym"},     {name(14), "gym"},     {name(15), "gym"},
               {name(16), "gym"},     {name(17), "gym"},     {name(18), "outdoors"},
               {name(19), "outdoors"}};
  return s;
}

StatusOr<Scenario> ScenarioByName(std::string_view name) {
  if (name.empty() || name == "none") return Scenario{};
  if (name == "thesis") return ThesisScenario();
  if (name == "dsads") return DsadsScenario();
  return InvalidArgument("unknown scenario '" + std::string(name) + "' (thesis, dsads, none)");
}

std::optional<Scenario> DefaultScenarioFor(std::span<const std::string> class_names) {
  for (Scenario s : {ThesisScenario(), DsadsScenario()}) {
    std::set<std::string> covered;
    for (const ScenarioContext& c : s.contexts) covered.insert(c.activities.begin(), c.activities.end());
    bool all = !class_names.empty();
    for (const std::string& c : class_names) all = all && covered.count(c) > 0;
    if (all) return s;
  }
  return std::nullopt;
}

std::string_view ContextModeName(ContextMode mode) {
  switch (mode) {
    case ContextMode::kNone: return "none";
    case ContextMode::kHard: return "hard";
    case ContextMode::kSoft: return "soft";
  }
  return "none";
}

StatusOr<ContextMode> ParseContextMode(std::string_view name) {
  if (name == "none") return ContextMode::kNone;
  if (name == "hard") return ContextMode::kHard;
  if (name == "soft") return ContextMode::kSoft;
  return InvalidArgument("context_mode '" + std::string(name) + "' is not one of hard, soft, none");
}

std::vector<int> MatchContexts(std::span<const double> start_s, std::span<const double> end_s,
                               std::span<const ContextEstimate> estimates) {
  std::vector<int> order(estimates.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    return estimates[static_cast<std::size_t>(a)].start_s < estimates[static_cast<std::size_t>(b)].start_s;
  });
  // prefix_end[i]: the latest end among order[0..i].
  std::vector<double> prefix_end(order.size());
  for (std::size_t i = 0; i < order.size(); ++i) {
    const double e = estimates[static_cast<std::size_t>(order[i])].end_s;
    prefix_end[i] = i == 0 ? e : std::max(prefix_end[i - 1], e);
  }
  std::vector<int> out(start_s.size(), -1);
  for (std::size_t w = 0; w < start_s.size(); ++w) {
    const double ws = start_s[w], we = end_s[w];
    // Estimates starting before the window end.
    std::size_t hi = static_cast<std::size_t>(
        std::lower_bound(order.begin(), order.end(), we,
                         [&](int a, double v) {
                           return estimates[static_cast<std::size_t>(a)].start_s < v;
                         }) -
        order.begin());
    double best = 0;
    int best_index = -1;
    for (std::size_t i = hi; i-- > 0;) {
      if (prefix_end[i] <= ws) break;
      const ContextEstimate& e = estimates[static_cast<std::size_t>(order[i])];
      const double overlap = std::min(we, e.end_s) - std::max(ws, e.start_s);
      if (overlap > best || (overlap == best && overlap > 0 && order[i] < best_index)) {
        best = overlap;
        best_index = order[i];
      }
    }
    out[w] = best > 0 ? best_index : -1;
  }
  return out;
}

Status ValidateContextEstimate(const ContextEstimate& e, const std::string& field) {
  if (!std::isfinite(e.start_s) || !std::isfinite(e.end_s) || !(e.start_s < e.end_s)) {
    return InvalidArgument(field + ": start_s must be finite and before end_s");
  }
  if (e.posterior.empty()) return InvalidArgument(field + ".posterior is empty");
  double sum = 0;
  std::set<std::string> names;
  for (std::size_t i = 0; i < e.posterior.size(); ++i) {
    const auto& [name, p] = e.posterior[i];
    const std::string f = field + ".posterior[" + std::to_string(i) + "]";
    if (name.empty()) return InvalidArgument(f + ".label is empty");
    if (!names.insert(name).second) return InvalidArgument(f + ": context '" + name + "' appears twice");
    if (!std::isfinite(p) || p < 0) return InvalidArgument(f + ".score must be a finite probability >= 0");
    sum += p;
  }
  if (!(sum > 0)) return InvalidArgument(field + ".posterior sums to 0");
  return Status::Ok();
}

SimulatedContext::SimulatedContext(int num_contexts, double accuracy, std::uint64_t seed)
    : num_contexts_(num_contexts), accuracy_(accuracy), state_(seed * 0x9E3779B97F4A7C15ull + 1) {
  if (accuracy_ >= 1.0 || num_contexts_ < 2) return;
  double lo = 0, hi = 20;
  for (int it = 0; it < 60; ++it) {
    const double mid = 0.5 * (lo + hi);
    (ArgmaxAccuracy(mid, num_contexts_) < accuracy_ ? lo : hi) = mid;
  }
  mu_ = 0.5 * (lo + hi);
}

double SimulatedContext::NextGaussian() {
  auto next = [this] {
    std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    z ^= z >> 31;
    return (static_cast<double>(z >> 11) + 0.5) * 0x1.0p-53;
  };
  const double u1 = next(), u2 = next();
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2 * std::numbers::pi * u2);
}

void SimulatedContext::Draw(int truth, std::span<double> posterior) {
  const std::size_t k = static_cast<std::size_t>(num_contexts_);
  if (accuracy_ >= 1.0 || num_contexts_ < 2) {
    for (std::size_t i = 0; i < k; ++i) posterior[i] = static_cast<int>(i) == truth ? 1.0 : 0.0;
    return;
  }
  double mx = -1e300;
  for (std::size_t i = 0; i < k; ++i) {
    const double z = (static_cast<int>(i) == truth ? mu_ : 0.0) + NextGaussian();
    posterior[i] = mu_ * z;
    mx = std::max(mx, posterior[i]);
  }
  double sum = 0;
  for (std::size_t i = 0; i < k; ++i) sum += (posterior[i] = std::exp(posterior[i] - mx));
  for (std::size_t i = 0; i < k; ++i) posterior[i] /= sum;
}

}  // namespace ambulo::motion::activity
