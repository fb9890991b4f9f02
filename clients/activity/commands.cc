#include "clients/command_util.h"
#include "clients/activity/commands.h"

#include <openssl/sha.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <sstream>

#include "ambulo/v1/common.pb.h"
#include "clients/activity/dsads_reader.h"
#include "motion/activity/dsads.h"
#include "storage/format/session_dir.h"

namespace ambulo::cli::activity {
namespace {

namespace fs = std::filesystem;
namespace ma = motion::activity;
using motion::Status;
using motion::StatusOr;
using nlohmann::json;

using cli::Fail;
using cli::OrFail;
using cli::Parent;
using cli::ReadFile;
using cli::WriteFile;

std::vector<std::string> SplitList(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) {
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

// Every session directory (a folder with session.json) under `root`, in path order.
StatusOr<std::vector<motion::Session>> ReadSessionRoot(const fs::path& root) {
  std::error_code ec;
  if (!fs::is_directory(root, ec)) return motion::NotFound(root.string() + " is not a directory");
  std::vector<fs::path> dirs;
  if (fs::exists(root / "session.json")) dirs.push_back(root);
  for (const auto& e : fs::recursive_directory_iterator(root)) {
    if (e.is_directory() && fs::exists(e.path() / "session.json")) dirs.push_back(e.path());
  }
  std::sort(dirs.begin(), dirs.end());
  if (dirs.empty()) return motion::NotFound("no session directories under " + root.string());
  std::vector<motion::Session> out;
  for (const fs::path& d : dirs) {
    StatusOr<motion::Session> s = storage::format::ReadSessionDir(d);
    if (!s.ok()) return Status(s.status().code(), d.string() + ": " + s.status().message());
    out.push_back(std::move(s).value());
  }
  return out;
}

// Sessions from a session root or, with --dsads, straight from the DSADS files.
struct DataArgs {
  std::string root;
  std::string dsads;
  std::string subjects;
  std::string sensors;
  std::string feature_set = "standard";
  double window_s = 2.0;
  double hop_s = 1.0;

  void Add(CLI::App* cmd, bool root_required) {
    auto* opt = cmd->add_option("root", root, "folder of session directories");
    if (root_required) opt->required(false);
    cmd->add_option("--dsads", dsads, "read DSADS dsads_p*.csv.xz from this folder instead");
    cmd->add_option("--subjects", subjects, "comma-separated patient ids to use (default all)");
    cmd->add_option("--sensors", sensors, "comma-separated sensor ids (default: all common)");
    cmd->add_option("--feature-set", feature_set, "basic | standard | full | acc");
    cmd->add_option("--window", window_s, "window length, s");
    cmd->add_option("--hop", hop_s, "window hop, s");
  }

  std::vector<motion::Session> Load() const {
    std::vector<motion::Session> sessions;
    const std::vector<std::string> subs = SplitList(subjects);
    if (!dsads.empty()) {
      sessions = OrFail(ReadDsadsDir(dsads, subs));
    } else {
      if (root.empty()) Fail(motion::InvalidArgument("give a session root or --dsads DIR"));
      sessions = OrFail(ReadSessionRoot(root));
      if (!subs.empty()) {
        std::erase_if(sessions, [&](const motion::Session& s) {
          return std::find(subs.begin(), subs.end(), s.meta.patient_id) == subs.end();
        });
      }
    }
    if (sessions.empty()) Fail(motion::NotFound("no sessions selected"));
    return sessions;
  }

  ma::FeatureSetSpec Spec() const { return OrFail(ma::FeatureSetByName(feature_set)); }
  ma::WindowParams Window() const { return {window_s, hop_s}; }
  std::vector<std::string> Sensors(const std::vector<motion::Session>& sessions) const {
    std::vector<std::string> s = SplitList(sensors);
    return s.empty() ? ma::CommonSensors(sessions) : s;
  }
};

StatusOr<ma::StructureNode> ParseNode(const json& j) {
  if (j.is_string()) return ma::StructureNode{j.get<std::string>(), {}};
  if (!j.is_object() || !j.contains("children") || !j["children"].is_array()) {
    return motion::InvalidArgument("structure node must be a class name or {name, children}");
  }
  ma::StructureNode node;
  node.name = j.value("name", std::string("node"));
  for (const json& c : j["children"]) {
    AMBULO_ASSIGN_OR_RETURN(ma::StructureNode child, ParseNode(c));
    node.children.push_back(std::move(child));
  }
  if (node.children.empty()) return motion::InvalidArgument("structure node '" + node.name + "' has no children");
  return node;
}

std::string Sha256Hex(const std::string& bytes) {
  unsigned char d[SHA256_DIGEST_LENGTH];
  SHA256(reinterpret_cast<const unsigned char*>(bytes.data()), bytes.size(), d);
  std::string hex;
  char buf[3];
  for (unsigned char c : d) {
    std::snprintf(buf, sizeof buf, "%02x", c);
    hex += buf;
  }
  return hex;
}

json ReportJson(const ma::TrainReport& report) {
  json j;
  j["chosen"] = report.chosen;
  j["structures"] = json::array();
  for (const ma::StructureReport& s : report.structures) {
    json js{{"name", s.name}, {"accepted", s.accepted}, {"reason", s.reason}};
    js["nodes"] = json::array();
    for (const ma::NodeReport& n : s.nodes) {
      json jn{{"name", n.name},
              {"rule", std::string(ma::RuleTypeName(n.rule))},
              {"error", n.error},
              {"features", n.features}};
      js["nodes"].push_back(std::move(jn));
    }
    j["structures"].push_back(std::move(js));
  }
  return j;
}

void Emit(const json& j, bool as_json) {
  if (as_json) {
    std::cout << j.dump() << "\n";
  } else {
    std::cout << j.dump(2) << "\n";
  }
}

}  // namespace

StatusOr<std::vector<ma::CandidateStructure>> ParseStructuresJson(const std::string& text) {
  json j = json::parse(text, nullptr, false);
  if (j.is_discarded()) return motion::InvalidArgument("structure file is not valid JSON");
  std::vector<json> items;
  if (j.is_object() && j.contains("structures")) {
    if (!j["structures"].is_array()) return motion::InvalidArgument("'structures' must be an array");
    for (const json& s : j["structures"]) items.push_back(s);
  } else {
    items.push_back(j);
  }
  std::vector<ma::CandidateStructure> out;
  for (const json& s : items) {
    if (!s.is_object() || !s.contains("tree")) return motion::InvalidArgument("a structure needs a 'tree'");
    ma::CandidateStructure c;
    c.name = s.value("name", "structure" + std::to_string(out.size()));
    AMBULO_ASSIGN_OR_RETURN(c.root, ParseNode(s["tree"]));
    if (c.root.is_leaf()) return motion::InvalidArgument("structure '" + c.name + "' is a single leaf");
    out.push_back(std::move(c));
  }
  return out;
}

json MetricsJson(const ma::EvalMetrics& m, const std::vector<std::string>& class_names) {
  json j;
  j["windows"] = m.num_windows;
  j["accuracy"] = m.accuracy;
  j["macro_f1"] = m.macro_f1;
  json per = json::object();
  for (std::size_t c = 0; c < m.per_class.size(); ++c) {
    const ma::ClassMetrics& cm = m.per_class[c];
    if (cm.support == 0) continue;
    per[class_names[c]] = {{"precision", cm.precision}, {"recall", cm.recall}, {"f1", cm.f1},
                           {"support", cm.support}};
  }
  j["per_class"] = per;
  j["confusion"] = m.confusion;
  return j;
}

std::string ModelFileBytes(const ma::ActivityModel& model, const std::string& report_json) {
  const std::string payload = ma::SerializeActivityModel(model);
  v1::Model m;
  m.set_kind(model.patient_id.empty() ? "activity" : "activity_personalization");
  m.set_version("activity/" + std::to_string(ma::kActivityModelVersion) + ":" +
                Sha256Hex(payload).substr(0, 16));
  m.set_schema_version(ma::kActivityModelVersion);
  m.set_payload(payload);
  m.set_training_report_json(report_json);
  m.set_patient_id(model.patient_id);
  std::string out;
  m.SerializeToString(&out);
  return out;
}

StatusOr<ma::ActivityModel> ParseModelFile(const std::string& bytes) {
  v1::Model m;
  if (!m.ParseFromString(bytes)) return motion::DataLoss("model file is not an ambulo.v1.Model");
  if (m.kind() != "activity" && m.kind() != "activity_personalization") {
    return motion::FailedPrecondition("model kind '" + m.kind() + "' is not an activity model");
  }
  if (m.schema_version() != ma::kActivityModelVersion) {
    return motion::FailedPrecondition("activity model schema version " +
                                      std::to_string(m.schema_version()) +
                                      " is not supported (this build reads version " +
                                      std::to_string(ma::kActivityModelVersion) + ")");
  }
  return ma::ParseActivityModel(m.payload());
}

void RegisterActivityCommands(CLI::App& app) {
  // import dsads
  {
    CLI::App* import = Parent(app, "import", "import public data sets as session directories");
    CLI::App* cmd = import->add_subcommand("dsads", "UCI DSADS: one session per subject × activity");
    auto dir = std::make_shared<std::string>();
    auto out = std::make_shared<std::string>();
    auto subjects = std::make_shared<std::string>();
    cmd->add_option("dsads-dir", *dir, "folder with dsads_p*.csv.xz")->required();
    cmd->add_option("out-root", *out, "output folder")->required();
    cmd->add_option("--subjects", *subjects, "comma-separated subjects (default all)");
    cmd->callback([dir, out, subjects] {
      const std::vector<motion::Session> sessions = OrFail(ReadDsadsDir(*dir, SplitList(*subjects)));
      for (const motion::Session& s : sessions) {
        const fs::path d = fs::path(*out) / (s.meta.patient_id + "_" + s.labels[0].activity);
        Status st = storage::format::WriteSessionDir(s, d);
        if (!st.ok()) Fail(st);
      }
      std::cerr << "imported " << sessions.size() << " sessions into " << *out << "\n";
      Emit(json{{"sessions", sessions.size()}, {"out_root", *out}}, true);
    });
  }
  // train activity
  {
    CLI::App* train = Parent(app, "train", "train models");
    CLI::App* cmd = train->add_subcommand("activity", "train the hybrid decision tree");
    auto args = std::make_shared<DataArgs>();
    auto out = std::make_shared<std::string>();
    auto structure = std::make_shared<std::string>();
    auto seed = std::make_shared<std::uint64_t>(1);
    auto th_err = std::make_shared<double>(0.25);
    args->Add(cmd, false);
    cmd->add_option("-o,--output", *out, "model file to write")->required();
    cmd->add_option("--structure", *structure, "JSON file with candidate structures");
    cmd->add_option("--seed", *seed, "training seed");
    cmd->add_option("--th-err", *th_err, "largest node error a structure may have");
    auto rules = std::make_shared<std::string>();
    auto svm_all_only = std::make_shared<bool>(false);
    cmd->add_option("--rules", *rules, "allowed node rules (gnb,kde_nb,svm_linear,svm_rbf)");
    cmd->add_flag("--svm-greedy", *svm_all_only, "also try node SVMs on the greedy feature subset");
    cmd->callback([args, out, structure, seed, th_err, rules, svm_all_only] {
      const std::vector<motion::Session> sessions = args->Load();
      ma::TrainConfig config;
      config.feature_set = args->Spec();
      config.window = args->Window();
      config.sensors = args->Sensors(sessions);
      config.tree.seed = *seed;
      config.tree.th_err = *th_err;
      config.tree.svm_try_greedy_features = *svm_all_only;
      if (!rules->empty()) {
        config.tree.rules.clear();
        for (const std::string& r : SplitList(*rules)) {
          std::optional<ma::RuleType> t = ma::ParseRuleType(r);
          if (!t) Fail(motion::InvalidArgument("unknown rule '" + r + "'"));
          config.tree.rules.push_back(*t);
        }
      }
      if (!structure->empty()) {
        config.structures = OrFail(ParseStructuresJson(OrFail(ReadFile(*structure))));
      }
      ma::TrainReport report;
      const ma::ActivityModel model = OrFail(ma::TrainActivityModel(sessions, config, &report));
      const json rj = ReportJson(report);
      Status st = WriteFile(*out, ModelFileBytes(model, rj.dump()));
      if (!st.ok()) Fail(st);
      std::cerr << "trained on " << sessions.size() << " sessions; structure " << report.chosen
                << "; wrote " << *out << "\n";
      Emit(json{{"model", *out}, {"report", rj}}, true);
    });
  }
  // classify
  {
    CLI::App* cmd = app.add_subcommand("classify", "classify the windows of one session");
    auto session = std::make_shared<std::string>();
    auto model_path = std::make_shared<std::string>();
    auto as_json = std::make_shared<bool>(false);
    cmd->add_option("session", *session, "session directory")->required();
    cmd->add_option("--model", *model_path, "model file")->required();
    cmd->add_flag("--json", *as_json, "one JSON object on stdout");
    cmd->callback([session, model_path, as_json] {
      const ma::ActivityModel model = OrFail(ParseModelFile(OrFail(ReadFile(*model_path))));
      const motion::Session s = OrFail(storage::format::ReadSessionDir(*session));
      const std::vector<ma::WindowResult> windows = OrFail(ma::ClassifySession(model, s));
      json j;
      j["session_id"] = s.meta.session_id;
      j["patient_id"] = s.meta.patient_id;
      j["windows"] = json::array();
      std::vector<int> counts(model.class_names.size(), 0);
      for (const ma::WindowResult& w : windows) {
        ++counts[static_cast<std::size_t>(w.activity)];
        j["windows"].push_back({{"start_s", w.start_s},
                                {"end_s", w.end_s},
                                {"activity", model.class_names[static_cast<std::size_t>(w.activity)]},
                                {"confidence", w.confidence}});
      }
      json summary = json::object();
      for (std::size_t c = 0; c < counts.size(); ++c) {
        if (counts[c] > 0) summary[model.class_names[c]] = counts[c];
      }
      j["summary"] = summary;
      Emit(j, *as_json);
    });
  }
  // eval activity
  {
    CLI::App* eval = Parent(app, "eval", "evaluate models");
    CLI::App* cmd = eval->add_subcommand("activity", "evaluate activity classification");
    auto args = std::make_shared<DataArgs>();
    auto protocol = std::make_shared<std::string>("loso");
    auto personalize = std::make_shared<double>(0.0);
    auto baselines = std::make_shared<bool>(false);
    auto as_json = std::make_shared<bool>(false);
    auto model_path = std::make_shared<std::string>();
    auto structure = std::make_shared<std::string>();
    auto rules = std::make_shared<std::string>();
    auto th_err = std::make_shared<double>(0.25);
    auto max_features = std::make_shared<int>(30);
    auto tie = std::make_shared<double>(0.0);
    auto svm_all_only = std::make_shared<bool>(false);
    auto cv_cell = std::make_shared<int>(10);
    auto test_subjects = std::make_shared<std::string>();
    auto no_recenter = std::make_shared<bool>(false);
    auto prior_rows = std::make_shared<double>(5.0);
    auto svm_fit = std::make_shared<int>(25);
    args->Add(cmd, false);
    cmd->add_option("--protocol", *protocol, "loso");
    cmd->add_option("--personalize", *personalize, "seconds per activity for personalization");
    cmd->add_flag("--baselines", *baselines, "also flat GNB, flat SVM and random forest");
    cmd->add_flag("--json", *as_json, "one JSON object on stdout");
    cmd->add_option("--model", *model_path, "test this model on the sessions instead");
    cmd->add_option("--structure", *structure, "JSON file with candidate structures");
    cmd->add_option("--rules", *rules, "allowed node rules (gnb,kde_nb,svm_linear,svm_rbf)");
    cmd->add_option("--th-err", *th_err, "largest node error a structure may have");
    cmd->add_option("--max-features", *max_features, "bound of the greedy feature selection");
    cmd->add_option("--tie-tolerance", *tie, "node candidates this close count as tied");
    cmd->add_option("--cv-per-cell", *cv_cell, "rows per (subject, class) for node selection");
    cmd->add_flag("--svm-greedy", *svm_all_only, "also try node SVMs on the greedy feature subset");
    cmd->add_flag("--no-recenter", *no_recenter, "personalization: keep the SVM input centre");
    cmd->add_option("--prior-rows", *prior_rows, "personalization: NB prior weight in rows");
    cmd->add_option("--test-subjects", *test_subjects, "only these LOSO folds (development)");
    cmd->add_option("--svm-fit-per-cell", *svm_fit, "SVM training rows per (subject, class)");
    cmd->callback([=] {
      const auto t0 = std::chrono::steady_clock::now();
      const std::vector<motion::Session> sessions = args->Load();
      json j;
      if (!model_path->empty()) {
        const ma::ActivityModel model = OrFail(ParseModelFile(OrFail(ReadFile(*model_path))));
        std::vector<int> truth, pred;
        std::map<std::string, std::pair<std::vector<int>, std::vector<int>>> by_subject;
        for (const motion::Session& s : sessions) {
          const std::vector<ma::WindowResult> windows = OrFail(ma::ClassifySession(model, s));
          for (const ma::WindowResult& w : windows) {
            std::string label;
            for (const motion::Label& l : s.labels) {
              if (l.start <= w.start_s + 1e-6 && l.end >= w.end_s - 1e-6) label = l.activity;
            }
            if (label.empty()) continue;
            const auto it = std::find(model.class_names.begin(), model.class_names.end(), label);
            if (it == model.class_names.end()) {
              Fail(motion::InvalidArgument("label '" + label + "' is not an activity of the model"));
            }
            const int y = static_cast<int>(it - model.class_names.begin());
            truth.push_back(y);
            pred.push_back(w.activity);
            by_subject[s.meta.patient_id].first.push_back(y);
            by_subject[s.meta.patient_id].second.push_back(w.activity);
          }
        }
        const int nc = static_cast<int>(model.class_names.size());
        j = MetricsJson(ma::ComputeMetrics(truth, pred, nc), model.class_names);
        j["protocol"] = "model";
        j["classes"] = model.class_names;
        j["subjects"] = json::array();
        for (const auto& [subject, tp] : by_subject) {
          const ma::EvalMetrics m = ma::ComputeMetrics(tp.first, tp.second, nc);
          j["subjects"].push_back({{"subject", subject}, {"accuracy", m.accuracy}, {"macro_f1", m.macro_f1}});
        }
      } else {
        if (*protocol != "loso") Fail(motion::InvalidArgument("unknown protocol '" + *protocol + "'"));
        const std::vector<std::string> sensors = args->Sensors(sessions);
        ma::Dataset data = OrFail(ma::BuildDataset(sessions, args->Spec(), args->Window(), sensors));
        std::cerr << "loso: " << data.x.rows << " windows, " << data.x.cols << " features, "
                  << data.num_classes() << " classes, " << data.num_groups() << " subjects\n";
        ma::LosoOptions options;
        options.baselines = *baselines;
        options.personalize_s = *personalize;
        options.window_length_s = args->window_s;
        options.tree.th_err = *th_err;
        options.tree.max_features = *max_features;
        options.tree.svm_fit_per_cell = *svm_fit;
        options.tree.tie_tolerance = *tie;
        options.personalize.recenter_svm = !*no_recenter;
        options.tree.svm_try_greedy_features = *svm_all_only;
        options.personalize.prior_rows = *prior_rows;
        options.tree.cv_per_cell = *cv_cell;
        options.test_subjects = SplitList(*test_subjects);
        if (!rules->empty()) {
          options.tree.rules.clear();
          for (const std::string& r : SplitList(*rules)) {
            std::optional<ma::RuleType> t = ma::ParseRuleType(r);
            if (!t) Fail(motion::InvalidArgument("unknown rule '" + r + "'"));
            options.tree.rules.push_back(*t);
          }
        }
        if (!structure->empty()) {
          options.structures = OrFail(ParseStructuresJson(OrFail(ReadFile(*structure))));
        }
        options.progress = [t0](const std::string& s) {
          const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
          std::cerr << "[" << static_cast<int>(el) << " s] " << s << "\n";
        };
        const ma::LosoResult r = OrFail(ma::RunLoso(data, options));
        j = MetricsJson(r.overall[0], data.class_names);
        j["protocol"] = "loso";
        j["method"] = "hybrid_tree";
        j["classes"] = data.class_names;
        j["sensors"] = sensors;
        j["feature_set"] = args->feature_set;
        j["features"] = data.x.cols;
        j["subjects"] = json::array();
        for (const ma::SubjectResult& s : r.subjects) {
          json js{{"subject", s.subject}, {"structure", s.structure}};
          for (std::size_t m = 0; m < r.methods.size(); ++m) {
            js[ma::MethodName(r.methods[m])] = {{"accuracy", s.methods[m].accuracy},
                                                {"macro_f1", s.methods[m].macro_f1}};
          }
          js["accuracy"] = s.methods[0].accuracy;
          js["macro_f1"] = s.methods[0].macro_f1;
          j["subjects"].push_back(std::move(js));
        }
        if (*baselines) {
          json b = json::object();
          for (std::size_t m = 1; m < r.methods.size(); ++m) {
            b[ma::MethodName(r.methods[m])] = MetricsJson(r.overall[m], data.class_names);
          }
          j["baselines"] = b;
        }
        if (r.has_personalization) {
          j["personalization"] = {
              {"seconds_per_activity", *personalize},
              {"population", MetricsJson(r.population_on_personal_test, data.class_names)},
              {"personalized", MetricsJson(r.personalized, data.class_names)},
              {"gain_macro_f1", r.personalized.macro_f1 - r.population_on_personal_test.macro_f1},
              {"gain_accuracy", r.personalized.accuracy - r.population_on_personal_test.accuracy},
              {"subject_gain_macro_f1", r.subject_gain_macro_f1}};
        }
      }
      j["elapsed_s"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      Emit(j, *as_json);
    });
  }
}

}  // namespace ambulo::cli::activity
