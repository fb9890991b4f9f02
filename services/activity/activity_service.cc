#include "services/activity/activity_service.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "motion/activity/model.h"
#include "motion/activity/stream.h"
#include "services/activity/model_codec.h"
#include "services/common/status_convert.h"
#include "storage/format/proto_convert.h"

namespace ambulo::services::activity {
namespace {

namespace ma = motion::activity;
namespace fmt = storage::format;
using motion::FailedPrecondition;
using motion::InvalidArgument;
using motion::Status;
using motion::StatusOr;

Status Prefixed(const Status& st, const std::string& prefix) {
  return Status(st.code(), prefix + ": " + st.message());
}

bool IsSnakeCase(const std::string& s) {
  if (s.empty()) return false;
  return std::all_of(s.begin(), s.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_';
  });
}

// A v1 Session → a validated motion::Session; errors name `what`.
StatusOr<motion::Session> SessionFromProto(const ambulo::v1::Session& proto, const std::string& what) {
  StatusOr<motion::Session> s = fmt::FromProto(proto);
  if (!s.ok()) return Prefixed(s.status(), what);
  Status valid = motion::ValidateSession(*s);
  if (!valid.ok()) return Prefixed(valid, what);
  return s;
}

StatusOr<std::vector<motion::Session>> LabelledSessions(
    const google::protobuf::RepeatedPtrField<ambulo::v1::Session>& protos) {
  if (protos.empty()) return InvalidArgument("sessions: at least one labelled session is needed");
  std::vector<motion::Session> out;
  for (int i = 0; i < protos.size(); ++i) {
    const std::string what = "sessions[" + std::to_string(i) + "]";
    AMBULO_ASSIGN_OR_RETURN(motion::Session s, SessionFromProto(protos[i], what));
    for (std::size_t k = 0; k < s.labels.size(); ++k) {
      const motion::Label& l = s.labels[k];
      const std::string field = what + ".labels[" + std::to_string(k) + "]";
      if (!IsSnakeCase(l.activity)) {
        return InvalidArgument(field + ".activity '" + l.activity +
                               "' is not an activity name (snake_case, session-format.md)");
      }
      if (!std::isfinite(l.start) || !std::isfinite(l.end) || !(l.end > l.start)) {
        return InvalidArgument(field + ": end must be after start");
      }
    }
    out.push_back(std::move(s));
  }
  return out;
}

// The model of a request with its optional overlay applied.
struct ResolvedModel {
  ma::ActivityModel model;
  std::string version;
};

StatusOr<ResolvedModel> ResolveModel(const ambulo::v1::Model& model,
                                     const ambulo::v1::Model* personalization) {
  ResolvedModel out;
  AMBULO_ASSIGN_OR_RETURN(out.model, FromModelProto(model, "model"));
  out.version = model.version().empty() ? ModelVersion(model.payload()) : model.version();
  if (personalization != nullptr && !personalization->payload().empty()) {
    AMBULO_ASSIGN_OR_RETURN(ma::ActivityModel overlay,
                            FromModelProto(*personalization, "personalization"));
    StatusOr<ma::ActivityModel> applied = ma::ApplyPersonalization(out.model, overlay);
    if (!applied.ok()) return Prefixed(applied.status(), "personalization");
    out.model = std::move(applied).value();
    out.version += "+" + (personalization->version().empty() ? ModelVersion(personalization->payload())
                                                             : personalization->version());
  }
  return out;
}

Status CheckPatient(const ma::ActivityModel& model, const std::string& session_patient) {
  if (!model.patient_id.empty() && !session_patient.empty() && model.patient_id != session_patient) {
    return FailedPrecondition("personalization is for patient '" + model.patient_id +
                              "', the session is of patient '" + session_patient + "'");
  }
  return Status::Ok();
}

void FillDecision(const ma::ActivityModel& model, const ma::WindowResult& w,
                  ambulo::v1::WindowDecision* d) {
  d->set_start_s(w.start_s);
  d->set_end_s(w.end_s);
  d->set_activity(model.class_names[static_cast<std::size_t>(w.activity)]);
  d->set_confidence(w.confidence);
  d->set_context(w.context);
  for (std::size_t c = 0; c < w.posterior.size(); ++c) {
    ambulo::v1::ClassScore* s = d->add_posterior();
    s->set_label(model.class_names[c]);
    s->set_score(w.posterior[c]);
  }
}

StatusOr<ma::ClassifyOptions> ClassifyOptionsFrom(const ambulo::v1::ClassifyActivityRequest& r) {
  ma::ClassifyOptions options;
  if (!r.context_mode().empty()) {
    StatusOr<ma::ContextMode> mode = ma::ParseContextMode(r.context_mode());
    if (!mode.ok()) return InvalidArgument(mode.status().message());
    options.mode = *mode;
  }
  for (int i = 0; i < r.contexts_size(); ++i) {
    const ambulo::v1::ContextPosterior& p = r.contexts(i);
    ma::ContextEstimate e{p.start_s(), p.end_s(), {}};
    for (const ambulo::v1::ClassScore& s : p.posterior()) e.posterior.emplace_back(s.label(), s.score());
    AMBULO_RETURN_IF_ERROR(ma::ValidateContextEstimate(e, "contexts[" + std::to_string(i) + "]"));
    options.contexts.push_back(std::move(e));
  }
  return options;
}

StatusOr<std::vector<ma::WindowResult>> ClassifyBatch(const ma::ActivityModel& model,
                                                      const ambulo::v1::FeatureBatch& batch,
                                                      const ma::ClassifyOptions& options) {
  const std::size_t nf = model.feature_names.size();
  ma::FeatureMatrix x;
  x.cols = static_cast<int>(nf);
  std::vector<double> start, end;
  for (int i = 0; i < batch.windows_size(); ++i) {
    const ambulo::v1::FeatureWindow& w = batch.windows(i);
    const std::string field = "windows.windows[" + std::to_string(i) + "]";
    if (i == 0 || w.feature_names_size() > 0) {
      const std::vector<std::string> names(w.feature_names().begin(), w.feature_names().end());
      if (names != model.feature_names) {
        for (std::size_t k = 0; k < std::min(names.size(), nf); ++k) {
          if (names[k] != model.feature_names[k]) {
            return FailedPrecondition(field + ".feature_names[" + std::to_string(k) + "] is '" +
                                      names[k] + "', the model expects '" + model.feature_names[k] + "'");
          }
        }
        return FailedPrecondition(field + ".feature_names has " + std::to_string(names.size()) +
                                  " names, the model expects " + std::to_string(nf));
      }
    }
    if (static_cast<std::size_t>(w.values_size()) != nf) {
      return InvalidArgument(field + ".values has " + std::to_string(w.values_size()) +
                             " values, the model expects " + std::to_string(nf));
    }
    if (!std::isfinite(w.start_s()) || !std::isfinite(w.end_s()) || !(w.end_s() > w.start_s())) {
      return InvalidArgument(field + ": end_s must be after start_s");
    }
    x.values.insert(x.values.end(), w.values().begin(), w.values().end());
    ++x.rows;
    start.push_back(w.start_s());
    end.push_back(w.end_s());
  }
  if (x.rows == 0) return InvalidArgument("windows.windows is empty");
  StatusOr<std::vector<ma::WindowResult>> r = ma::ClassifyFeatureRows(model, x, start, end, options);
  if (!r.ok()) return Prefixed(r.status(), "windows");
  return r;
}

}  // namespace

grpc::Status ActivityServiceImpl::Train(grpc::ServerContext*, const ambulo::v1::TrainActivityRequest* request,
                                        ambulo::v1::TrainActivityResponse* response) {
  StatusOr<std::vector<motion::Session>> sessions = LabelledSessions(request->sessions());
  if (!sessions.ok()) return ToGrpcStatus(sessions.status());
  ma::TrainConfig config;
  config.sensors.assign(request->sensors().begin(), request->sensors().end());
  config.tree.seed = request->seed() == 0 ? 1 : request->seed();
  if (Status st = ApplyTrainOptionsJson(request->options_json(), config); !st.ok()) {
    return ToGrpcStatus(st);
  }
  if (!request->structure_json().empty()) {
    StatusOr<std::vector<ma::CandidateStructure>> s = ParseStructuresJson(request->structure_json());
    if (!s.ok()) return ToGrpcStatus(Prefixed(s.status(), "structure_json"));
    config.structures = std::move(s).value();
  }
  ma::TrainReport report;
  StatusOr<ma::ActivityModel> model = ma::TrainActivityModel(*sessions, config, &report);
  if (!model.ok()) return ToGrpcStatus(model.status());
  *response->mutable_model() = ToModelProto(*model, TrainReportJson(report, *model).dump());
  return grpc::Status::OK;
}

grpc::Status ActivityServiceImpl::Classify(grpc::ServerContext*,
                                           const ambulo::v1::ClassifyActivityRequest* request,
                                           ambulo::v1::ClassifyActivityResponse* response) {
  if (!request->has_model()) return ToGrpcStatus(InvalidArgument("model is required"));
  StatusOr<ResolvedModel> m =
      ResolveModel(request->model(), request->has_personalization() ? &request->personalization() : nullptr);
  if (!m.ok()) return ToGrpcStatus(m.status());
  StatusOr<ma::ClassifyOptions> options = ClassifyOptionsFrom(*request);
  if (!options.ok()) return ToGrpcStatus(options.status());
  StatusOr<std::vector<ma::WindowResult>> windows = InvalidArgument("input: give a session or windows");
  if (request->has_session()) {
    StatusOr<motion::Session> s = SessionFromProto(request->session(), "session");
    if (!s.ok()) return ToGrpcStatus(s.status());
    if (Status st = CheckPatient(m->model, s->meta.patient_id); !st.ok()) return ToGrpcStatus(st);
    windows = ma::ClassifySession(m->model, *s, *options);
    if (!windows.ok()) windows = Prefixed(windows.status(), "session");
  } else if (request->has_windows()) {
    windows = ClassifyBatch(m->model, request->windows(), *options);
  }
  if (!windows.ok()) return ToGrpcStatus(windows.status());
  for (const ma::WindowResult& w : *windows) FillDecision(m->model, w, response->add_windows());
  response->set_model_version(m->version);
  return grpc::Status::OK;
}

grpc::Status ActivityServiceImpl::ClassifyStream(
    grpc::ServerContext*,
    grpc::ServerReaderWriter<ambulo::v1::WindowDecision, ambulo::v1::ClassifyStreamRequest>* stream) {
  ambulo::v1::ClassifyStreamRequest msg;
  if (!stream->Read(&msg)) return grpc::Status::OK;  // an empty stream
  if (!msg.has_setup()) return ToGrpcStatus(InvalidArgument("setup: the first message must be a StreamSetup"));
  const ambulo::v1::StreamSetup& setup = msg.setup();
  if (!setup.has_model()) return ToGrpcStatus(InvalidArgument("setup.model is required"));
  StatusOr<ResolvedModel> m =
      ResolveModel(setup.model(), setup.has_personalization() ? &setup.personalization() : nullptr);
  if (!m.ok()) return ToGrpcStatus(Prefixed(m.status(), "setup"));
  const ma::ActivityModel& model = m->model;
  StatusOr<motion::SessionMeta> meta = fmt::FromProto(setup.metadata());
  if (!meta.ok()) return ToGrpcStatus(Prefixed(meta.status(), "setup.metadata"));
  if (Status st = CheckPatient(model, meta->patient_id); !st.ok()) return ToGrpcStatus(st);
  // The extractor over the session's rates; frames are kept as acc, gyro [, mag].
  std::vector<ma::SensorInput> available;
  for (const motion::SensorInfo& s : meta->sensors) {
    if (!(s.rate_hz > 0)) {
      return ToGrpcStatus(InvalidArgument("setup.metadata.sensors: '" + s.id + "' needs rate_hz > 0"));
    }
    available.push_back({s.id, s.rate_hz, true});
  }
  StatusOr<ma::FeatureExtractor> fx = ma::ModelExtractor(model, available);
  if (!fx.ok()) return ToGrpcStatus(Prefixed(fx.status(), "setup.metadata"));
  const bool use_mag = model.feature_set.use_mag;
  const int stride = use_mag ? 9 : 6;
  std::vector<std::string> ids;
  for (const ma::SensorInput& s : fx->sensors()) ids.push_back(s.id);
  StatusOr<ma::StreamingWindows> queue =
      ma::StreamingWindows::Create(std::move(fx).value(), std::vector<int>(ids.size(), stride));
  if (!queue.ok()) return ToGrpcStatus(queue.status());
  std::optional<ma::WindowContext> context;
  if (!setup.context().empty()) {
    context = ma::ResolveContext(model, ma::ContextEstimate{0, 1, {{setup.context(), 1.0}}});
  }
  ma::ModelClassifier classifier(model);
  ma::WindowResult result;
  bool write_failed = false;
  const ma::StreamingWindows::EmitFn emit = [&](double start, double end, std::span<const float> row) {
    classifier.Classify(row.data(), context ? &*context : nullptr, model.default_context_mode, result);
    result.start_s = start;
    result.end_s = end;
    ambulo::v1::WindowDecision d;
    FillDecision(model, result, &d);
    if (!stream->Write(d)) write_failed = true;
  };
  std::vector<float> values;
  long block = 0;
  while (stream->Read(&msg)) {
    const std::string field = "imu[" + std::to_string(block++) + "]";
    if (!msg.has_imu()) return ToGrpcStatus(InvalidArgument(field + ": only ImuBlocks may follow the setup"));
    const ambulo::v1::ImuBlock& b = msg.imu();
    const auto info = std::find_if(meta->sensors.begin(), meta->sensors.end(),
                                   [&](const motion::SensorInfo& s) { return s.id == b.sensor_id(); });
    if (info == meta->sensors.end()) {
      return ToGrpcStatus(InvalidArgument(field + ".sensor_id '" + b.sensor_id() +
                                          "' is not a sensor of setup.metadata"));
    }
    const auto used = std::find(ids.begin(), ids.end(), b.sensor_id());
    if (used == ids.end()) continue;  // a sensor the model does not use
    StatusOr<motion::ImuStream> imu = fmt::FromProto(b, info->location, info->rate_hz);
    if (!imu.ok()) return ToGrpcStatus(Prefixed(imu.status(), field));
    if (use_mag && !imu->layout.has_mag) {
      return ToGrpcStatus(FailedPrecondition(field + ": sensor '" + b.sensor_id() +
                                             "' has no magnetometer, which the model needs"));
    }
    const int channels = imu->layout.num_channels();
    values.resize(imu->num_frames() * static_cast<std::size_t>(stride));
    for (std::size_t f = 0; f < imu->num_frames(); ++f) {
      std::copy_n(imu->data.data() + f * static_cast<std::size_t>(channels), stride,
                  values.data() + f * static_cast<std::size_t>(stride));
    }
    const int index = static_cast<int>(used - ids.begin());
    if (Status st = queue->Push(index, imu->t, values); !st.ok()) return ToGrpcStatus(Prefixed(st, field));
    if (Status st = queue->Poll(false, emit); !st.ok()) return ToGrpcStatus(st);
    if (write_failed) return grpc::Status(grpc::StatusCode::CANCELLED, "the client went away");
  }
  if (Status st = queue->Poll(true, emit); !st.ok()) return ToGrpcStatus(st);
  if (write_failed) return grpc::Status(grpc::StatusCode::CANCELLED, "the client went away");
  return grpc::Status::OK;
}

grpc::Status ActivityServiceImpl::Personalize(grpc::ServerContext*,
                                              const ambulo::v1::PersonalizeRequest* request,
                                              ambulo::v1::PersonalizeResponse* response) {
  if (!request->has_model()) return ToGrpcStatus(InvalidArgument("model is required"));
  StatusOr<ma::ActivityModel> model = FromModelProto(request->model(), "model");
  if (!model.ok()) return ToGrpcStatus(model.status());
  const double seconds = request->seconds_per_activity() == 0 ? 30.0 : request->seconds_per_activity();
  if (!std::isfinite(seconds) || !(seconds > 0)) {
    return ToGrpcStatus(InvalidArgument("seconds_per_activity must be > 0 (0 = 30 s)"));
  }
  StatusOr<std::vector<motion::Session>> sessions = LabelledSessions(request->sessions());
  if (!sessions.ok()) return ToGrpcStatus(sessions.status());
  std::string patient = request->patient_id();
  for (std::size_t i = 0; i < sessions->size(); ++i) {
    std::string& p = (*sessions)[i].meta.patient_id;
    if (patient.empty()) patient = p;
    if (!p.empty() && p != patient) {
      return ToGrpcStatus(InvalidArgument("sessions[" + std::to_string(i) + "].metadata.patient_id '" + p +
                                          "' differs from patient '" + patient + "'"));
    }
    p = patient;  // one patient, one group
  }
  if (patient.empty()) return ToGrpcStatus(InvalidArgument("patient_id is required (or set it on the sessions)"));
  StatusOr<ma::ActivityModel> personal = ma::PersonalizeModel(*model, *sessions, seconds);
  if (!personal.ok()) return ToGrpcStatus(personal.status());
  personal->patient_id = patient;
  const nlohmann::json report{{"base_version", request->model().version()},
                              {"patient_id", patient},
                              {"seconds_per_activity", seconds},
                              {"sessions", sessions->size()}};
  *response->mutable_personalization() = ToModelProto(*personal, report.dump());
  return grpc::Status::OK;
}

}  // namespace ambulo::services::activity
