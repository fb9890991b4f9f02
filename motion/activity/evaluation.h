// Classification metrics and the leave-one-subject-out (LOSO) protocol: for each subject, every
// model is trained on the other subjects' windows only and tested on that subject's windows.
#pragma once

#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <vector>

#include "motion/activity/dataset.h"
#include "motion/activity/hybrid_tree.h"
#include "motion/activity/scenario.h"
#include "motion/core/status.h"

namespace ambulo::motion::activity {

struct ClassMetrics {
  double precision = 0, recall = 0, f1 = 0;
  int support = 0;  // true windows of the class
};

struct EvalMetrics {
  int num_windows = 0;
  double accuracy = 0;
  double macro_f1 = 0;  // mean F1 over classes with support > 0
  std::vector<ClassMetrics> per_class;
  std::vector<std::vector<int>> confusion;  // [truth][predicted]
};

// `truth`/`predicted` are class indices in [0, num_classes).
EvalMetrics ComputeMetrics(std::span<const int> truth, std::span<const int> predicted,
                           int num_classes);

enum class Method { kHybridTree, kFlatGnb, kFlatSvm, kRandomForest };
std::string MethodName(Method m);  // "hybrid_tree", "flat_gnb", "flat_svm", "random_forest"

struct LosoOptions {
  TreeTrainOptions tree;
  // Candidate structures for the tree; empty → the DSADS default (when its classes cover the
  // data) followed by the automatic confusion-grouping structure.
  std::vector<CandidateStructure> structures;
  bool baselines = false;
  RandomForestParams forest;
  int forest_per_cell = 40;  // training rows per (subject, class) for the forest
  // Personalization: the first `personalize_s` seconds of each (session, class) of the test
  // subject refit the tree; only windows starting at or after that point are tested, for both
  // the population and the personalized tree. 0 = off.
  double personalize_s = 0;
  double window_length_s = 2.0;
  PersonalizeOptions personalize;
  std::vector<std::string> test_subjects;  // empty → every subject is a test fold
  // Context-guided models: with a scenario that has contexts, each fold also trains one tree
  // per context (on the training subjects) and tests the universal tree against the context
  // models given simulated context decisions (SimulatedContext) of each accuracy in
  // `context_accuracies`, in hard and soft mode. The true context of a window is the
  // scenario's PrimaryContext of its activity.
  Scenario scenario;
  std::vector<double> context_accuracies;
  std::uint64_t context_seed = 7;
  std::function<void(const std::string&)> progress;  // optional log sink (e.g. stderr)
};

struct ContextEvalResult {
  double accuracy = 0;  // simulated context accuracy (the target)
  double measured_context_accuracy = 0;  // argmax decisions that were right
  EvalMetrics hard;
  EvalMetrics soft;
};

struct SubjectResult {
  std::string subject;
  std::vector<EvalMetrics> methods;  // LosoResult::methods order
  std::string structure;             // the tree structure chosen for this fold
};

struct LosoResult {
  std::vector<Method> methods;
  std::vector<EvalMetrics> overall;  // pooled over all test subjects
  std::vector<SubjectResult> subjects;
  // With personalization: the population tree and the personalized tree on the same windows.
  bool has_personalization = false;
  EvalMetrics population_on_personal_test;
  EvalMetrics personalized;
  std::vector<double> subject_gain_macro_f1;  // per subject, personalized − population
  // With context models: the universal tree (no context) on the same windows, then one entry
  // per context accuracy.
  bool has_context = false;
  EvalMetrics no_context;
  std::vector<ContextEvalResult> context;
};

StatusOr<LosoResult> RunLoso(const Dataset& data, const LosoOptions& options);

// Rows of group `g` split for personalization: `adapt` = windows inside the first `seconds` of
// each (session, class); `test` = windows starting at or after that point.
void SplitForPersonalization(const Dataset& data, int g, double seconds, double window_length_s,
                             std::vector<int>& adapt, std::vector<int>& test);

}  // namespace ambulo::motion::activity
