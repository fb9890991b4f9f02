#include "storage/format/context_model.h"

#include "motion/context/serialize.h"

namespace ambulo::storage::format {

namespace mc = motion::context;

ambulo::v1::Model ContextModelToProto(const mc::ContextModel& model,
                                      const std::string& training_report_json) {
  const std::string payload = mc::SerializeContextModel(model);
  ambulo::v1::Model m;
  m.set_kind("context");
  m.set_version("context/" + std::to_string(mc::kContextModelSchemaVersion) + ":" +
                mc::ContentHash(payload));
  m.set_schema_version(mc::kContextModelSchemaVersion);
  m.set_payload(payload);
  m.set_training_report_json(training_report_json);
  return m;
}

motion::StatusOr<mc::ContextModel> ContextModelFromProto(const ambulo::v1::Model& m) {
  if (m.kind() != "context") {
    return motion::FailedPrecondition("model.kind '" + m.kind() + "' is not a context model");
  }
  if (m.schema_version() != 0 && m.schema_version() != mc::kContextModelSchemaVersion) {
    return motion::FailedPrecondition("model.schema_version " + std::to_string(m.schema_version()) +
                                      " is not supported (this build reads " +
                                      std::to_string(mc::kContextModelSchemaVersion) + ")");
  }
  if (m.payload().empty()) return motion::InvalidArgument("model.payload is empty");
  auto parsed = mc::ParseContextModel(m.payload());
  if (!parsed.ok()) {
    return motion::Status(parsed.status().code(), "model.payload: " + parsed.status().message());
  }
  return parsed;
}

}  // namespace ambulo::storage::format
