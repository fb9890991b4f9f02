// A trained context committee as the v1 Model message that storage keeps and ContextService
// receives: kind "context", schema_version = motion::context::kContextModelSchemaVersion, payload
// = SerializeContextModel's bytes, version "context/<schema>:<FNV-1a-64 of the payload>". The
// CLI's model files are this message serialized, so a model trained offline loads in the service
// and vice versa.
#pragma once

#include <string>

#include "ambulo/v1/common.pb.h"
#include "motion/context/committee.h"
#include "motion/core/status.h"

namespace ambulo::storage::format {

ambulo::v1::Model ContextModelToProto(const motion::context::ContextModel& model,
                                      const std::string& training_report_json);

// FAILED_PRECONDITION when `kind` is not "context" or the schema version is not this build's;
// DATA_LOSS when the payload does not parse.
motion::StatusOr<motion::context::ContextModel> ContextModelFromProto(const ambulo::v1::Model& m);

}  // namespace ambulo::storage::format
