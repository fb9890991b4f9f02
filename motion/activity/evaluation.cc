#include "motion/activity/evaluation.h"

#include <algorithm>
#include <map>
#include <utility>

#include "motion/activity/dsads.h"
#include "motion/activity/model.h"

namespace ambulo::motion::activity {
namespace {

std::vector<int> Labels(const Dataset& data, std::span<const int> rows) {
  std::vector<int> y;
  for (int r : rows) y.push_back(data.y[static_cast<std::size_t>(r)]);
  return y;
}

std::vector<int> PredictTree(const HybridTree& tree, const Dataset& data, std::span<const int> rows) {
  TreeClassifier classifier(tree);
  std::vector<double> post(static_cast<std::size_t>(tree.num_classes));
  std::vector<int> out;
  for (int r : rows) out.push_back(classifier.Classify(data.x.row(r), post));
  return out;
}

bool CoversAll(const CandidateStructure& s, const Dataset& data) {
  std::vector<std::string> leaves;
  CollectLeaves(s.root, leaves);
  for (const std::string& c : data.class_names) {
    if (std::find(leaves.begin(), leaves.end(), c) == leaves.end()) return false;
  }
  return true;
}

}  // namespace

EvalMetrics ComputeMetrics(std::span<const int> truth, std::span<const int> predicted,
                           int num_classes) {
  EvalMetrics m;
  const std::size_t k = static_cast<std::size_t>(num_classes);
  m.confusion.assign(k, std::vector<int>(k, 0));
  m.num_windows = static_cast<int>(truth.size());
  int correct = 0;
  for (std::size_t i = 0; i < truth.size(); ++i) {
    ++m.confusion[static_cast<std::size_t>(truth[i])][static_cast<std::size_t>(predicted[i])];
    if (truth[i] == predicted[i]) ++correct;
  }
  m.accuracy = truth.empty() ? 0.0 : static_cast<double>(correct) / static_cast<double>(truth.size());
  m.per_class.resize(k);
  double f1_sum = 0;
  int f1_count = 0;
  for (std::size_t c = 0; c < k; ++c) {
    int tp = m.confusion[c][c], support = 0, predicted_c = 0;
    for (std::size_t j = 0; j < k; ++j) {
      support += m.confusion[c][j];
      predicted_c += m.confusion[j][c];
    }
    ClassMetrics& cm = m.per_class[c];
    cm.support = support;
    cm.precision = predicted_c > 0 ? static_cast<double>(tp) / predicted_c : 0.0;
    cm.recall = support > 0 ? static_cast<double>(tp) / support : 0.0;
    cm.f1 = cm.precision + cm.recall > 0
                ? 2 * cm.precision * cm.recall / (cm.precision + cm.recall)
                : 0.0;
    if (support > 0) {
      f1_sum += cm.f1;
      ++f1_count;
    }
  }
  m.macro_f1 = f1_count > 0 ? f1_sum / f1_count : 0.0;
  return m;
}

std::string MethodName(Method m) {
  switch (m) {
    case Method::kHybridTree: return "hybrid_tree";
    case Method::kFlatGnb: return "flat_gnb";
    case Method::kFlatSvm: return "flat_svm";
    case Method::kRandomForest: return "random_forest";
  }
  return "unknown";
}

void SplitForPersonalization(const Dataset& data, int g, double seconds, double window_length_s,
                             std::vector<int>& adapt, std::vector<int>& test) {
  adapt.clear();
  test.clear();
  std::map<std::pair<int, int>, double> first;
  const std::vector<int> rows = data.RowsOfGroup(g);
  for (int r : rows) {
    const auto key = std::make_pair(data.session[static_cast<std::size_t>(r)],
                                    data.y[static_cast<std::size_t>(r)]);
    const double s = data.start_s[static_cast<std::size_t>(r)];
    auto it = first.find(key);
    if (it == first.end() || s < it->second) first[key] = s;
  }
  for (int r : rows) {
    const auto key = std::make_pair(data.session[static_cast<std::size_t>(r)],
                                    data.y[static_cast<std::size_t>(r)]);
    const double start = data.start_s[static_cast<std::size_t>(r)];
    const double cut = first[key] + seconds;
    if (start + window_length_s <= cut + 1e-9) {
      adapt.push_back(r);
    } else if (start >= cut - 1e-9) {
      test.push_back(r);
    }
  }
}

StatusOr<LosoResult> RunLoso(const Dataset& data, const LosoOptions& options) {
  if (data.num_groups() < 2) return FailedPrecondition("LOSO needs at least two subjects");
  LosoResult result;
  result.methods.push_back(Method::kHybridTree);
  if (options.baselines) {
    result.methods.insert(result.methods.end(),
                          {Method::kFlatGnb, Method::kFlatSvm, Method::kRandomForest});
  }
  const std::size_t nm = result.methods.size();
  std::vector<std::vector<int>> all_truth(nm), all_pred(nm);
  std::vector<int> pop_truth, pop_pred, pers_pred;
  const bool with_context = !options.scenario.contexts.empty() && !options.context_accuracies.empty();
  const std::size_t na = options.context_accuracies.size();
  std::vector<int> ctx_truth, ctx_none;
  std::vector<std::vector<int>> ctx_hard(na), ctx_soft(na);
  std::vector<long> ctx_right(na, 0), ctx_total(na, 0);
  // Contexts of the scenario that hold a class of the data, and each class's true context.
  std::vector<std::string> context_names;
  for (const ScenarioContext& c : options.scenario.contexts) context_names.push_back(c.name);
  std::vector<int> true_context(static_cast<std::size_t>(data.num_classes()), -1);
  for (int c = 0; c < data.num_classes(); ++c) {
    const std::string primary = options.scenario.PrimaryContext(data.class_names[static_cast<std::size_t>(c)]);
    for (std::size_t k = 0; k < context_names.size(); ++k) {
      if (context_names[k] == primary) true_context[static_cast<std::size_t>(c)] = static_cast<int>(k);
    }
    if (with_context && true_context[static_cast<std::size_t>(c)] < 0) {
      return InvalidArgument("class '" + data.class_names[static_cast<std::size_t>(c)] +
                             "' is in no context of scenario '" + options.scenario.name + "'");
    }
  }
  auto log = [&](const std::string& s) {
    if (options.progress) options.progress(s);
  };
  for (int g = 0; g < data.num_groups(); ++g) {
    const std::string& subject = data.group_names[static_cast<std::size_t>(g)];
    if (!options.test_subjects.empty() &&
        std::find(options.test_subjects.begin(), options.test_subjects.end(), subject) ==
            options.test_subjects.end()) {
      continue;
    }
    const std::vector<int> train = data.RowsNotOfGroup(g);
    const std::vector<int> test = data.RowsOfGroup(g);
    if (test.empty()) continue;
    SubjectResult sr;
    sr.subject = subject;
    const std::vector<int> truth = Labels(data, test);
    // The hybrid tree, with candidate structures built from the training subjects only.
    std::vector<CandidateStructure> candidates = options.structures;
    if (candidates.empty()) {
      CandidateStructure def = DsadsDefaultStructure();
      if (CoversAll(def, data)) candidates.push_back(std::move(def));
      StatusOr<CandidateStructure> automatic = AutoStructure(data, train, options.tree);
      if (automatic.ok()) candidates.push_back(std::move(automatic).value());
    }
    TrainReport report;
    AMBULO_ASSIGN_OR_RETURN(HybridTree tree,
                            TrainHybridTree(data, train, candidates, options.tree, &report));
    sr.structure = report.chosen;
    std::vector<int> pred = PredictTree(tree, data, test);
    sr.methods.push_back(ComputeMetrics(truth, pred, data.num_classes()));
    all_truth[0].insert(all_truth[0].end(), truth.begin(), truth.end());
    all_pred[0].insert(all_pred[0].end(), pred.begin(), pred.end());
    log("loso " + subject + ": hybrid_tree (" + report.chosen + ") accuracy " +
        std::to_string(sr.methods.back().accuracy) + " macro_f1 " +
        std::to_string(sr.methods.back().macro_f1));
    if (with_context) {
      ActivityModel cm;
      cm.class_names = data.class_names;
      cm.feature_names = data.feature_names;
      cm.tree = tree;
      cm.scenario = options.scenario;
      AMBULO_ASSIGN_OR_RETURN(cm.context_trees,
                              TrainContextTrees(data, train, options.scenario, options.structures,
                                                options.tree));
      AMBULO_RETURN_IF_ERROR(CheckActivityModel(cm));
      ModelClassifier classifier(cm);
      WindowResult wr;
      ctx_truth.insert(ctx_truth.end(), truth.begin(), truth.end());
      ctx_none.insert(ctx_none.end(), pred.begin(), pred.end());
      for (std::size_t a = 0; a < na; ++a) {
        SimulatedContext sim(static_cast<int>(context_names.size()), options.context_accuracies[a],
                             options.context_seed + 1000 * static_cast<std::uint64_t>(g) + a);
        std::vector<double> post(context_names.size());
        ContextEstimate estimate;
        for (int r : test) {
          const int tc = true_context[static_cast<std::size_t>(data.y[static_cast<std::size_t>(r)])];
          sim.Draw(tc, post);
          estimate.posterior.clear();
          for (std::size_t k = 0; k < post.size(); ++k) estimate.posterior.emplace_back(context_names[k], post[k]);
          const WindowContext wc = ResolveContext(cm, estimate);
          const int decided = static_cast<int>(std::max_element(post.begin(), post.end()) - post.begin());
          ctx_right[a] += decided == tc ? 1 : 0;
          ++ctx_total[a];
          classifier.Classify(data.x.row(r), &wc, ContextMode::kHard, wr);
          ctx_hard[a].push_back(wr.activity);
          classifier.Classify(data.x.row(r), &wc, ContextMode::kSoft, wr);
          ctx_soft[a].push_back(wr.activity);
        }
        const std::size_t n = test.size();
        const std::vector<int> h(ctx_hard[a].end() - static_cast<std::ptrdiff_t>(n), ctx_hard[a].end());
        const std::vector<int> so(ctx_soft[a].end() - static_cast<std::ptrdiff_t>(n), ctx_soft[a].end());
        log("loso " + subject + ": context accuracy " + std::to_string(options.context_accuracies[a]) +
            " hard macro_f1 " + std::to_string(ComputeMetrics(truth, h, data.num_classes()).macro_f1) +
            " soft macro_f1 " + std::to_string(ComputeMetrics(truth, so, data.num_classes()).macro_f1));
      }
    }
    if (options.personalize_s > 0) {
      std::vector<int> adapt, ptest;
      SplitForPersonalization(data, g, options.personalize_s, options.window_length_s, adapt, ptest);
      AMBULO_ASSIGN_OR_RETURN(HybridTree personal,
                              PersonalizeTree(tree, data, adapt, options.personalize));
      const std::vector<int> ptruth = Labels(data, ptest);
      const std::vector<int> before = PredictTree(tree, data, ptest);
      const std::vector<int> after = PredictTree(personal, data, ptest);
      pop_truth.insert(pop_truth.end(), ptruth.begin(), ptruth.end());
      pop_pred.insert(pop_pred.end(), before.begin(), before.end());
      pers_pred.insert(pers_pred.end(), after.begin(), after.end());
      const double gain = ComputeMetrics(ptruth, after, data.num_classes()).macro_f1 -
                          ComputeMetrics(ptruth, before, data.num_classes()).macro_f1;
      result.subject_gain_macro_f1.push_back(gain);
      log("loso " + subject + ": personalization (" + std::to_string(adapt.size()) +
          " windows) macro_f1 gain " + std::to_string(gain));
    }
    if (options.baselines) {
      for (std::size_t mi = 1; mi < nm; ++mi) {
        const Method method = result.methods[mi];
        std::vector<int> bpred;
        if (method == Method::kRandomForest) {
          const std::vector<int> rows = SubsampleRows(data, train, options.forest_per_cell);
          const std::vector<int> labels = Labels(data, rows);
          std::vector<int> all(static_cast<std::size_t>(data.x.cols));
          for (int f = 0; f < data.x.cols; ++f) all[static_cast<std::size_t>(f)] = f;
          AMBULO_ASSIGN_OR_RETURN(
              RandomForest forest,
              RandomForest::Fit({&data.x, rows, labels, data.num_classes()}, all, options.forest));
          for (int r : test) bpred.push_back(forest.Predict(data.x.row(r)));
        } else {
          TreeTrainOptions flat = options.tree;
          flat.force_rule = method == Method::kFlatGnb ? RuleType::kGaussianNb : RuleType::kSvmRbf;
          const CandidateStructure structure = FlatStructure(data.class_names);
          AMBULO_ASSIGN_OR_RETURN(HybridTree flat_tree,
                                  BuildTree(data, train, structure, flat, false, nullptr));
          bpred = PredictTree(flat_tree, data, test);
        }
        sr.methods.push_back(ComputeMetrics(truth, bpred, data.num_classes()));
        all_truth[mi].insert(all_truth[mi].end(), truth.begin(), truth.end());
        all_pred[mi].insert(all_pred[mi].end(), bpred.begin(), bpred.end());
        log("loso " + subject + ": " + MethodName(method) + " accuracy " +
            std::to_string(sr.methods.back().accuracy) + " macro_f1 " +
            std::to_string(sr.methods.back().macro_f1));
      }
    }
    result.subjects.push_back(std::move(sr));
  }
  for (std::size_t mi = 0; mi < nm; ++mi) {
    result.overall.push_back(ComputeMetrics(all_truth[mi], all_pred[mi], data.num_classes()));
  }
  if (options.personalize_s > 0) {
    result.has_personalization = true;
    result.population_on_personal_test = ComputeMetrics(pop_truth, pop_pred, data.num_classes());
    result.personalized = ComputeMetrics(pop_truth, pers_pred, data.num_classes());
  }
  if (with_context) {
    result.has_context = true;
    result.no_context = ComputeMetrics(ctx_truth, ctx_none, data.num_classes());
    for (std::size_t a = 0; a < na; ++a) {
      ContextEvalResult c;
      c.accuracy = options.context_accuracies[a];
      c.measured_context_accuracy =
          ctx_total[a] > 0 ? static_cast<double>(ctx_right[a]) / static_cast<double>(ctx_total[a]) : 0.0;
      c.hard = ComputeMetrics(ctx_truth, ctx_hard[a], data.num_classes());
      c.soft = ComputeMetrics(ctx_truth, ctx_soft[a], data.num_classes());
      result.context.push_back(std::move(c));
    }
  }
  return result;
}

}  // namespace ambulo::motion::activity
