// ambulo.v1.ActivityService: a stateless translator between the v1 API and motion/activity.
//
//   Train        labelled sessions → ambulo.v1.Model (kind "activity", payload = the model bytes
//                of motion/activity/model.h, version "activity/<schema>:<sha256 prefix>",
//                training_report_json). options_json: see model_codec.h. seed 0 means 1 (the CLI
//                default), so the service and `ambulo train activity` give the same bytes.
//   Classify     a Session (features are extracted as in ClassifySession) or a FeatureBatch
//                (feature_names of the first window must equal the model's, in order), with an
//                optional personalization overlay (a model of kind "activity_personalization"
//                for the same classes/features; its patient must be the session's when both are
//                set) and optional ContextPosterior list (each window takes the one overlapping
//                it most) with context_mode "hard" | "soft" | "" (the model's default). A
//                context the scenario does not name sends its mass to the universal tree.
//                model_version is the model's version, "+<overlay version>" with an overlay.
//   ClassifyStream  StreamSetup first (model, optional overlay, the session metadata with sensor
//                ids and rates, optional context name), then ImuBlocks in time order per sensor;
//                one WindowDecision per completed window, the same windows and numbers as
//                Classify on the whole session (motion/activity/stream.h); the rest of the
//                windows when the client half-closes.
//   Personalize  model + a short labelled recording of one patient → overlay model (kind
//                "activity_personalization", patient_id set); seconds_per_activity 0 = 30 s.
//
// Bad input gets INVALID_ARGUMENT (malformed request, NaN, labels that are no activity name or no
// class of the model), FAILED_PRECONDITION (a sensor the model needs is missing, a model of
// another kind or schema version, an overlay that does not fit) or DATA_LOSS (corrupt payload),
// with the field named in the message.
#pragma once

#include <grpcpp/grpcpp.h>

#include "ambulo/v1/activity.grpc.pb.h"

namespace ambulo::services::activity {

class ActivityServiceImpl final : public ambulo::v1::ActivityService::Service {
 public:
  ActivityServiceImpl() = default;

  grpc::Status Train(grpc::ServerContext* context, const ambulo::v1::TrainActivityRequest* request,
                     ambulo::v1::TrainActivityResponse* response) override;
  grpc::Status Classify(grpc::ServerContext* context,
                        const ambulo::v1::ClassifyActivityRequest* request,
                        ambulo::v1::ClassifyActivityResponse* response) override;
  grpc::Status ClassifyStream(
      grpc::ServerContext* context,
      grpc::ServerReaderWriter<ambulo::v1::WindowDecision, ambulo::v1::ClassifyStreamRequest>* stream)
      override;
  grpc::Status Personalize(grpc::ServerContext* context, const ambulo::v1::PersonalizeRequest* request,
                           ambulo::v1::PersonalizeResponse* response) override;
};

}  // namespace ambulo::services::activity
