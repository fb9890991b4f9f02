#include "clients/context/evaluate.h"

#include <algorithm>
#include <map>
#include <numeric>
#include <set>

namespace ambulo::cli::context {

namespace mc = motion::context;
using motion::StatusOr;

nlohmann::json ReportJson(const mc::ClassificationReport& r) {
  nlohmann::json j;
  j["windows"] = r.windows;
  j["accuracy"] = r.accuracy;
  j["macro_f1"] = r.macro_f1;
  j["coverage"] = r.coverage;
  nlohmann::json per = nlohmann::json::object();
  for (const mc::ClassFigures& f : r.per_class) {
    per[f.label] = {{"precision", f.precision}, {"recall", f.recall}, {"f1", f.f1},
                    {"support", f.support}, {"predicted", f.predicted}};
  }
  j["per_context"] = std::move(per);
  return j;
}

namespace {

struct Split {
  std::string name;
  std::vector<int> train;
  std::vector<int> test;
  std::vector<int> adapt;
};

struct Collected {
  std::vector<std::string> truth;
  std::vector<std::string> committee;
  std::array<std::vector<std::string>, mc::kNumMembers> members;
  std::vector<std::string> baseline;
  nlohmann::json alphas = nlohmann::json::array();
};

std::vector<Split> MakeSplits(const WindowedData& wd, const EvalOptions& o, motion::Status* status) {
  const int n = static_cast<int>(wd.data.windows.size());
  std::vector<Split> splits;
  std::map<std::string, std::vector<int>> by_user;
  for (int i = 0; i < n; ++i) by_user[wd.origin[i].patient_id].push_back(i);
  if (o.protocol == "per-user") {
    for (auto& [user, rows] : by_user) {
      std::stable_sort(rows.begin(), rows.end(), [&](int a, int b) {
        return wd.origin[a].abs_start_s < wd.origin[b].abs_start_s;
      });
      Split s;
      s.name = user;
      const std::size_t half = rows.size() / 2;
      s.train.assign(rows.begin(), rows.begin() + static_cast<std::ptrdiff_t>(half));
      s.test.assign(rows.begin() + static_cast<std::ptrdiff_t>(half), rows.end());
      std::sort(s.train.begin(), s.train.end());
      std::sort(s.test.begin(), s.test.end());
      splits.push_back(std::move(s));
    }
  } else if (o.protocol == "louo") {
    for (auto& [user, rows] : by_user) {
      Split s;
      s.name = user;
      std::set<int> held(rows.begin(), rows.end());
      for (int i = 0; i < n; ++i) {
        if (!held.count(i)) s.train.push_back(i);
      }
      std::vector<int> ordered = rows;
      std::stable_sort(ordered.begin(), ordered.end(), [&](int a, int b) {
        return wd.origin[a].abs_start_s < wd.origin[b].abs_start_s;
      });
      const std::size_t na = std::min<std::size_t>(static_cast<std::size_t>(std::max(o.adapt_windows, 0)),
                                                   ordered.size());
      s.adapt.assign(ordered.begin(), ordered.begin() + static_cast<std::ptrdiff_t>(na));
      s.test.assign(ordered.begin() + static_cast<std::ptrdiff_t>(na), ordered.end());
      std::sort(s.adapt.begin(), s.adapt.end());
      std::sort(s.test.begin(), s.test.end());
      splits.push_back(std::move(s));
    }
  } else if (o.protocol == "kfold") {
    const int k = std::max(2, o.folds);
    std::map<std::string, std::vector<int>> by_class;
    for (int i = 0; i < n; ++i) by_class[wd.data.labels[i]].push_back(i);
    std::vector<int> fold(n, 0);
    for (auto& [c, rows] : by_class) {
      for (std::size_t r = 0; r < rows.size(); ++r) {
        fold[rows[r]] = static_cast<int>(r * static_cast<std::size_t>(k) / rows.size());
      }
    }
    for (int f = 0; f < k; ++f) {
      Split s;
      s.name = "fold" + std::to_string(f);
      for (int i = 0; i < n; ++i) (fold[i] == f ? s.test : s.train).push_back(i);
      splits.push_back(std::move(s));
    }
  } else {
    *status = motion::InvalidArgument("unknown protocol '" + o.protocol +
                                      "' (per-user, louo or kfold)");
  }
  return splits;
}

}  // namespace

StatusOr<nlohmann::json> EvaluateProtocol(const WindowedData& wd, const EvalOptions& o) {
  motion::Status st;
  std::vector<Split> splits = MakeSplits(wd, o, &st);
  AMBULO_RETURN_IF_ERROR(st);
  if (wd.data.windows.empty()) return motion::FailedPrecondition("no labelled windows to evaluate");
  Collected all;
  std::array<bool, mc::kNumMembers> trained{};  // members that exist in at least one split
  nlohmann::json per_split = nlohmann::json::array();
  for (const Split& s : splits) {
    if (s.train.empty() || s.test.empty()) {
      return motion::FailedPrecondition("split " + s.name + ": empty training or test set");
    }
    mc::ContextData train = Subset(wd.data, s.train);
    mc::ContextData test = Subset(wd.data, s.test);
    AMBULO_ASSIGN_OR_RETURN(mc::ContextModel model, mc::TrainContextModel(train, o.params));
    if (!s.adapt.empty()) {
      AMBULO_ASSIGN_OR_RETURN(model, mc::AdaptCommitteeWeights(std::move(model), Subset(wd.data, s.adapt)));
    }
    AMBULO_ASSIGN_OR_RETURN(std::vector<mc::ContextDecision> dec, mc::ClassifyContext(model, test));
    Collected c;
    c.truth = test.labels;
    for (const mc::ContextDecision& d : dec) {
      c.committee.push_back(d.context);
      for (int m = 0; m < mc::kNumMembers; ++m) {
        const int v = d.members[m].Vote();
        c.members[m].push_back(v >= 0 ? model.classes[v] : std::string(mc::kUnknownContext));
      }
    }
    nlohmann::json js = {{"split", s.name}, {"train_windows", train.windows.size()},
                         {"test_windows", test.windows.size()}};
    nlohmann::json alpha = nlohmann::json::object();
    for (int m = 0; m < mc::kNumMembers; ++m) {
      if (!model.HasMember(static_cast<mc::MemberKind>(m))) continue;
      trained[m] = true;
      alpha[std::string(mc::MemberName(static_cast<mc::MemberKind>(m)))] = {
          {"alpha", model.alpha[m]}, {"validation_accuracy", model.validation_accuracy[m]},
          {"validation_coverage", model.validation_coverage[m]}};
    }
    js["members"] = alpha;
    if (o.baseline) {
      AMBULO_ASSIGN_OR_RETURN(mc::BaselineModel b, mc::TrainBaseline(train, o.params, o.forest));
      AMBULO_ASSIGN_OR_RETURN(c.baseline, mc::PredictBaseline(b, test));
      js["baseline_macro_f1"] = mc::EvaluateClassification(c.truth, c.baseline).macro_f1;
    }
    const mc::ClassificationReport r = mc::EvaluateClassification(c.truth, c.committee);
    js["accuracy"] = r.accuracy;
    js["macro_f1"] = r.macro_f1;
    per_split.push_back(std::move(js));
    all.truth.insert(all.truth.end(), c.truth.begin(), c.truth.end());
    all.committee.insert(all.committee.end(), c.committee.begin(), c.committee.end());
    for (int m = 0; m < mc::kNumMembers; ++m) {
      all.members[m].insert(all.members[m].end(), c.members[m].begin(), c.members[m].end());
    }
    all.baseline.insert(all.baseline.end(), c.baseline.begin(), c.baseline.end());
  }
  nlohmann::json out = ReportJson(mc::EvaluateClassification(all.truth, all.committee));
  out["protocol"] = o.protocol;
  nlohmann::json members = nlohmann::json::object();
  for (int m = 0; m < mc::kNumMembers; ++m) {
    if (!o.params.use[m] || !trained[m]) continue;  // e.g. no Wi-Fi in ExtraSensory
    members[std::string(mc::MemberName(static_cast<mc::MemberKind>(m)))] =
        ReportJson(mc::EvaluateClassification(all.truth, all.members[m]));
  }
  out["members"] = std::move(members);
  if (o.baseline) {
    nlohmann::json b = ReportJson(mc::EvaluateClassification(all.truth, all.baseline));
    b["model"] = "random_forest";
    b["trees"] = o.forest.trees;
    out["baseline"] = std::move(b);
  }
  out["splits"] = std::move(per_split);
  const mc::CommitteeParams& cp = o.params.committee;
  out["options"] = {{"rule", std::string(mc::CombineRuleName(cp.rule))},
                    {"smoothing", std::string(mc::SmoothingName(cp.smoothing))},
                    {"unknown_below", cp.unknown_below},
                    {"seed", o.params.seed},
                    {"adapt_windows", o.adapt_windows}};
  return out;
}

StatusOr<nlohmann::json> EvaluateModel(const WindowedData& wd, const mc::ContextModel& model) {
  AMBULO_ASSIGN_OR_RETURN(std::vector<mc::ContextDecision> dec, mc::ClassifyContext(model, wd.data));
  std::vector<std::string> committee;
  std::array<std::vector<std::string>, mc::kNumMembers> members;
  for (const mc::ContextDecision& d : dec) {
    committee.push_back(d.context);
    for (int m = 0; m < mc::kNumMembers; ++m) {
      const int v = d.members[m].Vote();
      members[m].push_back(v >= 0 ? model.classes[v] : std::string(mc::kUnknownContext));
    }
  }
  nlohmann::json out = ReportJson(mc::EvaluateClassification(wd.data.labels, committee));
  out["protocol"] = "model";
  nlohmann::json mj = nlohmann::json::object();
  for (int m = 0; m < mc::kNumMembers; ++m) {
    if (!model.HasMember(static_cast<mc::MemberKind>(m))) continue;
    mj[std::string(mc::MemberName(static_cast<mc::MemberKind>(m)))] =
        ReportJson(mc::EvaluateClassification(wd.data.labels, members[m]));
  }
  out["members"] = std::move(mj);
  return out;
}

}  // namespace ambulo::cli::context
