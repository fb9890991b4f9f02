#include "clients/gateway_client.h"

#include <algorithm>
#include <map>

#include "services/common/status_convert.h"
#include "storage/format/proto_convert.h"

namespace ambulo::cli {
namespace {

namespace fmt = ambulo::storage::format;
namespace v1 = ambulo::v1;

template <typename T>
void Append(std::vector<T>& to, std::vector<T>&& from) {
  to.insert(to.end(), std::make_move_iterator(from.begin()), std::make_move_iterator(from.end()));
}

// Sorts parts by their first timestamp (stable: equal times keep the server's order).
template <typename Part, typename FirstT>
void SortParts(std::vector<Part>& parts, FirstT first_t) {
  std::stable_sort(parts.begin(), parts.end(),
                   [&](const Part& a, const Part& b) { return first_t(a) < first_t(b); });
}

}  // namespace

std::shared_ptr<grpc::Channel> MakeChannel(const std::string& address) {
  grpc::ChannelArguments args;
  args.SetInt(GRPC_ARG_INITIAL_RECONNECT_BACKOFF_MS, 100);
  args.SetInt(GRPC_ARG_MIN_RECONNECT_BACKOFF_MS, 100);
  args.SetInt(GRPC_ARG_MAX_RECONNECT_BACKOFF_MS, 2000);
  args.SetMaxReceiveMessageSize(256 << 20);
  return grpc::CreateCustomChannel(address, grpc::InsecureChannelCredentials(), args);
}

void PrepareContext(grpc::ClientContext& context, const std::string& token,
                    std::chrono::milliseconds timeout) {
  if (!token.empty()) context.AddMetadata("authorization", "Bearer " + token);
  context.set_deadline(std::chrono::system_clock::now() + timeout);
}

motion::Status FromGrpc(const grpc::Status& status) { return services::FromGrpcStatus(status); }

bool IsRetryable(motion::StatusCode code) {
  return code == motion::StatusCode::kUnavailable ||
         code == motion::StatusCode::kDeadlineExceeded ||
         code == motion::StatusCode::kResourceExhausted;
}

motion::StatusOr<v1::CreateDeviceResponse> CreateDevice(const std::string& address,
                                                        const std::string& admin_token,
                                                        const v1::CreateDeviceRequest& request) {
  auto stub = v1::AdminService::NewStub(MakeChannel(address));
  grpc::ClientContext context;
  PrepareContext(context, admin_token, std::chrono::seconds(30));
  v1::CreateDeviceResponse response;
  const grpc::Status st = stub->CreateDevice(&context, request, &response);
  if (!st.ok()) return FromGrpc(st);
  return response;
}

motion::StatusOr<v1::UploadStatus> GetUploadStatus(v1::IngestService::StubInterface& stub,
                                                   const std::string& token,
                                                   const std::string& session_id,
                                                   std::chrono::milliseconds timeout) {
  grpc::ClientContext context;
  PrepareContext(context, token, timeout);
  v1::GetUploadStatusRequest request;
  request.set_session_id(session_id);
  v1::UploadStatus response;
  const grpc::Status st = stub.GetUploadStatus(&context, request, &response);
  if (!st.ok()) return FromGrpc(st);
  return response;
}

motion::StatusOr<motion::Session> ExportSession(const std::string& address,
                                                const std::string& token,
                                                const std::string& session_id) {
  auto stub = v1::IngestService::NewStub(MakeChannel(address));
  grpc::ClientContext context;
  PrepareContext(context, token, std::chrono::minutes(10));
  v1::ExportSessionRequest request;
  request.set_session_id(session_id);
  auto reader = stub->ExportSession(&context, request);

  motion::Session session;
  bool have_meta = false;
  std::map<std::string, std::vector<motion::ImuStream>> imu_parts;
  std::vector<std::vector<motion::WifiObservation>> wifi_parts;
  std::vector<motion::AudioFeatures> audio_parts;
  std::vector<std::vector<motion::SkeletonSample>> skeleton_parts;
  std::vector<std::vector<motion::HandSample>> hand_parts;
  v1::ExportSessionResponse msg;
  motion::Status bad;
  while (reader->Read(&msg)) {
    if (msg.has_metadata()) {
      auto meta = fmt::FromProto(msg.metadata());
      if (!meta.ok()) {
        bad = meta.status();
        break;
      }
      session.meta = std::move(meta).value();
      have_meta = true;
      continue;
    }
    if (!msg.has_payload()) continue;
    const v1::ChunkPayload& p = msg.payload();
    if (p.has_imu()) {
      const motion::SensorInfo* info = nullptr;
      for (const auto& s : session.meta.sensors) {
        if (s.id == p.imu().sensor_id()) info = &s;
      }
      if (info == nullptr) {
        bad = motion::DataLoss("export: chunk for unknown sensor '" + p.imu().sensor_id() + "'");
        break;
      }
      auto imu = fmt::FromProto(p.imu(), info->location, info->rate_hz);
      if (!imu.ok()) {
        bad = imu.status();
        break;
      }
      if (imu->num_frames() > 0) imu_parts[info->id].push_back(std::move(imu).value());
    } else if (p.has_wifi()) {
      auto w = fmt::FromProto(p.wifi());
      if (!w.ok()) {
        bad = w.status();
        break;
      }
      if (!w->empty()) wifi_parts.push_back(std::move(w).value());
    } else if (p.has_audio()) {
      auto a = fmt::FromProto(p.audio());
      if (!a.ok()) {
        bad = a.status();
        break;
      }
      if (!a->t.empty()) audio_parts.push_back(std::move(a).value());
    } else if (p.has_skeleton()) {
      auto k = fmt::FromProto(p.skeleton());
      if (!k.ok()) {
        bad = k.status();
        break;
      }
      if (!k->empty()) skeleton_parts.push_back(std::move(k).value());
    } else if (p.has_hand()) {
      auto h = fmt::FromProto(p.hand());
      if (!h.ok()) {
        bad = h.status();
        break;
      }
      if (!h->empty()) hand_parts.push_back(std::move(h).value());
    } else if (p.has_labels()) {
      for (const auto& l : p.labels().labels()) session.labels.push_back(fmt::FromProto(l));
    }
  }
  if (!bad.ok()) {
    context.TryCancel();
    static_cast<void>(reader->Finish());
    return bad;
  }
  const grpc::Status st = reader->Finish();
  if (!st.ok()) return FromGrpc(st);
  if (!have_meta) return motion::DataLoss("export: the server sent no session metadata");

  for (const auto& info : session.meta.sensors) {
    motion::ImuStream imu;
    imu.sensor_id = info.id;
    imu.location = info.location;
    imu.rate_hz = info.rate_hz;
    auto& parts = imu_parts[info.id];
    SortParts(parts, [](const motion::ImuStream& s) { return s.t.front(); });
    if (!parts.empty()) imu.layout = parts.front().layout;
    for (auto& part : parts) {
      if (!(part.layout == imu.layout)) {
        return motion::DataLoss("export: imu/" + info.id + ": chunks with different channels");
      }
      Append(imu.t, std::move(part.t));
      Append(imu.data, std::move(part.data));
    }
    session.imus.push_back(std::move(imu));
  }
  SortParts(wifi_parts, [](const auto& w) { return w.front().t; });
  for (auto& w : wifi_parts) Append(session.wifi, std::move(w));
  if (!audio_parts.empty()) {
    SortParts(audio_parts, [](const motion::AudioFeatures& a) { return a.t.front(); });
    motion::AudioFeatures audio;
    audio.names = audio_parts.front().names;
    for (auto& a : audio_parts) {
      if (a.names != audio.names) return motion::DataLoss("export: audio chunks with different columns");
      Append(audio.t, std::move(a.t));
      Append(audio.values, std::move(a.values));
    }
    session.audio = std::move(audio);
  }
  SortParts(skeleton_parts, [](const auto& k) { return k.front().t; });
  for (auto& k : skeleton_parts) Append(session.skeleton, std::move(k));
  SortParts(hand_parts, [](const auto& h) { return h.front().t; });
  for (auto& h : hand_parts) Append(session.hand, std::move(h));
  std::stable_sort(session.labels.begin(), session.labels.end(),
                   [](const motion::Label& a, const motion::Label& b) { return a.start < b.start; });

  if (motion::Status v = motion::ValidateSession(session); !v.ok()) {
    return motion::DataLoss("export: the exported session is not valid: " + v.message());
  }
  return session;
}

}  // namespace ambulo::cli
