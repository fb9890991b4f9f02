#include "motion/context/metrics.h"

#include <cassert>
#include <map>

#include "motion/context/types.h"

namespace ambulo::motion::context {

ClassificationReport EvaluateClassification(const std::vector<std::string>& truth,
                                            const std::vector<std::string>& predicted) {
  assert(truth.size() == predicted.size());
  ClassificationReport r;
  r.windows = static_cast<int>(truth.size());
  std::map<std::string, ClassFigures> per;
  int correct = 0;
  int covered = 0;
  for (std::size_t i = 0; i < truth.size(); ++i) {
    per[truth[i]].support++;
    const bool unknown = predicted[i] == kUnknownContext;
    if (!unknown) {
      per[predicted[i]].predicted++;
      ++covered;
    }
    if (truth[i] == predicted[i]) ++correct;
  }
  std::map<std::string, int> tp;
  for (std::size_t i = 0; i < truth.size(); ++i) {
    if (truth[i] == predicted[i]) tp[truth[i]]++;
  }
  double f1_sum = 0;
  for (auto& [label, f] : per) {
    f.label = label;
    const int t = tp.count(label) ? tp[label] : 0;
    f.precision = f.predicted > 0 ? static_cast<double>(t) / f.predicted : 0.0;
    f.recall = f.support > 0 ? static_cast<double>(t) / f.support : 0.0;
    f.f1 = f.precision + f.recall > 0 ? 2 * f.precision * f.recall / (f.precision + f.recall) : 0.0;
    f1_sum += f.f1;
    r.per_class.push_back(f);
  }
  if (r.windows > 0) {
    r.accuracy = static_cast<double>(correct) / r.windows;
    r.coverage = static_cast<double>(covered) / r.windows;
  }
  r.macro_f1 = per.empty() ? 0.0 : f1_sum / static_cast<double>(per.size());
  return r;
}

}  // namespace ambulo::motion::context
