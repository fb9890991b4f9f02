#include "services/activity/model_codec.h"

#include <openssl/sha.h>

#include <cstdio>
#include <set>

namespace ambulo::services::activity {
namespace {

namespace ma = motion::activity;
using motion::InvalidArgument;
using motion::Status;
using motion::StatusOr;
using nlohmann::json;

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

StatusOr<ma::StructureNode> ParseNode(const json& j) {
  if (j.is_string()) return ma::StructureNode{j.get<std::string>(), {}};
  if (!j.is_object() || !j.contains("children") || !j["children"].is_array()) {
    return InvalidArgument("structure node must be a class name or {name, children}");
  }
  ma::StructureNode node;
  node.name = j.value("name", std::string("node"));
  for (const json& c : j["children"]) {
    AMBULO_ASSIGN_OR_RETURN(ma::StructureNode child, ParseNode(c));
    node.children.push_back(std::move(child));
  }
  if (node.children.empty()) return InvalidArgument("structure node '" + node.name + "' has no children");
  return node;
}

}  // namespace

std::string ModelVersion(const std::string& payload) {
  return "activity/" + std::to_string(ma::kActivityModelVersion) + ":" + Sha256Hex(payload).substr(0, 16);
}

ambulo::v1::Model ToModelProto(const ma::ActivityModel& model, const std::string& training_report_json) {
  ambulo::v1::Model m;
  const std::string payload = ma::SerializeActivityModel(model);
  m.set_kind(model.patient_id.empty() ? "activity" : "activity_personalization");
  m.set_version(ModelVersion(payload));
  m.set_schema_version(ma::kActivityModelVersion);
  m.set_payload(payload);
  m.set_training_report_json(training_report_json);
  m.set_patient_id(model.patient_id);
  return m;
}

StatusOr<ma::ActivityModel> FromModelProto(const ambulo::v1::Model& m, const std::string& field) {
  if (m.payload().empty()) return InvalidArgument(field + ".payload is empty");
  if (m.kind() != "activity" && m.kind() != "activity_personalization") {
    return motion::FailedPrecondition(field + ".kind '" + m.kind() + "' is not an activity model");
  }
  if (m.schema_version() < ma::kOldestActivityModelVersion ||
      m.schema_version() > ma::kActivityModelVersion) {
    return motion::FailedPrecondition(
        field + ".schema_version " + std::to_string(m.schema_version()) +
        " is not supported (this build reads activity model versions " +
        std::to_string(ma::kOldestActivityModelVersion) + " to " +
        std::to_string(ma::kActivityModelVersion) + ")");
  }
  StatusOr<ma::ActivityModel> parsed = ma::ParseActivityModel(m.payload());
  if (!parsed.ok()) {
    return Status(parsed.status().code(), field + ".payload: " + parsed.status().message());
  }
  return parsed;
}

StatusOr<std::vector<ma::CandidateStructure>> ParseStructuresJson(const std::string& text) {
  json j = json::parse(text, nullptr, false);
  if (j.is_discarded()) return InvalidArgument("structure JSON is not valid JSON");
  std::vector<json> items;
  if (j.is_object() && j.contains("structures")) {
    if (!j["structures"].is_array()) return InvalidArgument("'structures' must be an array");
    for (const json& s : j["structures"]) items.push_back(s);
  } else {
    items.push_back(j);
  }
  std::vector<ma::CandidateStructure> out;
  for (const json& s : items) {
    if (!s.is_object() || !s.contains("tree")) return InvalidArgument("a structure needs a 'tree'");
    ma::CandidateStructure c;
    c.name = s.value("name", "structure" + std::to_string(out.size()));
    AMBULO_ASSIGN_OR_RETURN(c.root, ParseNode(s["tree"]));
    if (c.root.is_leaf()) return InvalidArgument("structure '" + c.name + "' is a single leaf");
    out.push_back(std::move(c));
  }
  return out;
}

StatusOr<ma::Scenario> ParseScenarioJson(const json& j) {
  if (j.is_string()) return ma::ScenarioByName(j.get<std::string>());
  if (!j.is_object() || !j.contains("contexts") || !j["contexts"].is_object()) {
    return InvalidArgument("scenario must be a name or {\"name\", \"contexts\": {context: [activities]}}");
  }
  ma::Scenario s;
  s.name = j.value("name", std::string("custom"));
  for (const auto& [context, acts] : j["contexts"].items()) {
    if (!acts.is_array() || acts.empty()) {
      return InvalidArgument("scenario.contexts." + context + " must be a non-empty list of activities");
    }
    ma::ScenarioContext c{context, {}};
    for (const json& a : acts) {
      if (!a.is_string()) return InvalidArgument("scenario.contexts." + context + ": activities are strings");
      c.activities.push_back(a.get<std::string>());
    }
    s.contexts.push_back(std::move(c));
  }
  if (j.contains("primary")) {
    if (!j["primary"].is_object()) return InvalidArgument("scenario.primary must map activity to context");
    for (const auto& [activity, context] : j["primary"].items()) {
      if (!context.is_string() || s.Find(context.get<std::string>()) == nullptr) {
        return InvalidArgument("scenario.primary." + activity + " must name a context of the scenario");
      }
      s.primary.emplace_back(activity, context.get<std::string>());
    }
  }
  return s;
}

Status ApplyTrainOptionsJson(const std::string& text, ma::TrainConfig& config) {
  if (text.empty()) return Status::Ok();
  json j = json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return InvalidArgument("options_json is not a JSON object");
  static const std::set<std::string> kKeys = {"feature_set", "window_s", "hop_s", "rules", "th_err",
                                              "max_features", "scenario", "context_mode"};
  for (const auto& [key, value] : j.items()) {
    if (kKeys.count(key) == 0) return InvalidArgument("options_json: unknown key '" + key + "'");
  }
  try {
    if (j.contains("feature_set")) {
      AMBULO_ASSIGN_OR_RETURN(config.feature_set, ma::FeatureSetByName(j["feature_set"].get<std::string>()));
    }
    if (j.contains("window_s")) config.window.length_s = j["window_s"].get<double>();
    if (j.contains("hop_s")) config.window.hop_s = j["hop_s"].get<double>();
    if (!(config.window.length_s > 0) || !(config.window.hop_s > 0)) {
      return InvalidArgument("options_json: window_s and hop_s must be > 0");
    }
    if (j.contains("rules")) {
      AMBULO_ASSIGN_OR_RETURN(config.tree.rules, ma::ParseRuleSet(j["rules"].get<std::string>()));
    }
    if (j.contains("th_err")) config.tree.th_err = j["th_err"].get<double>();
    if (j.contains("max_features")) config.tree.max_features = j["max_features"].get<int>();
    if (config.tree.max_features < 1) return InvalidArgument("options_json: max_features must be >= 1");
    if (j.contains("scenario") && !(j["scenario"].is_string() && j["scenario"] == "auto")) {
      AMBULO_ASSIGN_OR_RETURN(ma::Scenario s, ParseScenarioJson(j["scenario"]));
      config.scenario = std::move(s);
    }
    if (j.contains("context_mode")) {
      AMBULO_ASSIGN_OR_RETURN(config.default_context_mode,
                              ma::ParseContextMode(j["context_mode"].get<std::string>()));
    }
  } catch (const json::exception& e) {
    return InvalidArgument(std::string("options_json: a value has the wrong type (") + e.what() + ")");
  }
  return Status::Ok();
}

json TrainReportJson(const ma::TrainReport& report, const ma::ActivityModel& model) {
  json j;
  j["chosen"] = report.chosen;
  j["structures"] = json::array();
  for (const ma::StructureReport& s : report.structures) {
    json js{{"name", s.name}, {"accepted", s.accepted}, {"reason", s.reason}};
    js["nodes"] = json::array();
    for (const ma::NodeReport& n : s.nodes) {
      js["nodes"].push_back({{"name", n.name},
                             {"rule", std::string(ma::RuleTypeName(n.rule))},
                             {"error", n.error},
                             {"features", n.features}});
    }
    j["structures"].push_back(std::move(js));
  }
  j["classes"] = model.class_names;
  j["scenario"] = model.scenario.name;
  j["default_context_mode"] = std::string(ma::ContextModeName(model.default_context_mode));
  j["context_models"] = json::array();
  for (const ma::ContextTree& ct : model.context_trees) {
    std::vector<std::string> classes;
    for (int c : ct.classes) classes.push_back(model.class_names[static_cast<std::size_t>(c)]);
    json nodes = json::array();
    for (const ma::TreeNode& n : ct.tree.nodes) {
      nodes.push_back({{"name", n.name}, {"rule", std::string(ma::RuleTypeName(n.rule.type))},
                       {"error", n.cv_error}, {"features", n.rule.features().size()}});
    }
    j["context_models"].push_back({{"context", ct.context}, {"classes", classes},
                                   {"structure", ct.tree.structure_name}, {"nodes", nodes}});
  }
  return j;
}

}  // namespace ambulo::services::activity
