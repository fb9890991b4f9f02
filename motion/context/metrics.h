// Classification figures: accuracy, macro-F1 and per-class precision/recall/F1.
#pragma once

#include <string>
#include <vector>

namespace ambulo::motion::context {

struct ClassFigures {
  std::string label;
  int support = 0;    // windows whose truth is this class
  int predicted = 0;  // windows predicted as this class
  double precision = 0.0;
  double recall = 0.0;
  double f1 = 0.0;
};

struct ClassificationReport {
  int windows = 0;
  double accuracy = 0.0;   // share of windows predicted right; "unknown" counts as wrong
  double macro_f1 = 0.0;   // mean F1 over the classes in truth ∪ predictions (not "unknown")
  double coverage = 0.0;   // share of windows not predicted "unknown"
  std::vector<ClassFigures> per_class;  // sorted by label
};

// `truth` and `predicted` have equal sizes; predictions may be kUnknownContext.
ClassificationReport EvaluateClassification(const std::vector<std::string>& truth,
                                            const std::vector<std::string>& predicted);

}  // namespace ambulo::motion::context
