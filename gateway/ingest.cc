#include "gateway/ingest.h"

#include <algorithm>
#include <charconv>
#include <limits>
#include <map>
#include <set>
#include <utility>

#include "storage/db/audit.h"
#include "storage/db/auth.h"
#include "storage/db/ingest.h"
#include "storage/db/jobs.h"
#include "storage/format/chunk_codec.h"
#include "storage/format/proto_convert.h"
#include "storage/format/session_dir.h"
#include "services/common/log.h"

namespace ambulo::gateway {
namespace {

using motion::InvalidArgument;
using motion::Status;
using motion::StatusCode;
using motion::StatusOr;
namespace db = storage::db;
namespace fmt = storage::format;
namespace v1 = ambulo::v1;

Status WithPrefix(const std::string& prefix, const Status& s) {
  if (s.ok()) return s;
  return {s.code(), prefix + s.message()};
}

Status PermissionDenied(std::string m) { return {StatusCode::kPermissionDenied, std::move(m)}; }
Status Unauthenticated(std::string m) { return {StatusCode::kUnauthenticated, std::move(m)}; }
Status TooLarge(std::string m) { return {StatusCode::kResourceExhausted, std::move(m)}; }

std::string StreamKey(const std::string& stream, const std::string& sensor_id) {
  return sensor_id.empty() ? stream : stream + "/" + sensor_id;
}

// UUIDs are compared in PostgreSQL's canonical lower-case form.
std::string CanonicalId(std::string_view id) {
  std::string out(id);
  std::transform(out.begin(), out.end(), out.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return out;
}

std::string JsonString(std::string_view s) { return "\"" + services::JsonEscape(s) + "\""; }

// Adds " (line L)" after the first "frame N" / "row N" of a validation message, for CSV files
// whose data row N is on line N + 2 (line 1 is the header).
std::string WithCsvLine(const std::string& message) {
  for (std::string_view word : {"frame ", "row "}) {
    const auto pos = message.find(word);
    if (pos == std::string::npos) continue;
    const char* begin = message.data() + pos + word.size();
    const char* end = message.data() + message.size();
    std::uint64_t row = 0;
    auto [ptr, ec] = std::from_chars(begin, end, row);
    if (ec != std::errc() || ptr == begin) continue;
    const auto cut = static_cast<std::size_t>(ptr - message.data());
    return message.substr(0, cut) + " (line " + std::to_string(row + 2) + ")" + message.substr(cut);
  }
  return message;
}

// Splits a columnar block into pieces of at most `rows` rows. `per_row` lists, for each repeated
// field, how many values one row holds; `copy(dst, src, begin, end)` copies rows [begin, end).
template <typename Block, typename Copy>
std::vector<Block> SplitRows(const Block& block, std::size_t n, std::size_t rows, Copy copy) {
  std::vector<Block> out;
  if (n == 0) {
    out.push_back(block);
    return out;
  }
  for (std::size_t b = 0; b < n; b += rows) {
    Block piece;
    copy(piece, block, b, std::min(n, b + rows));
    out.push_back(std::move(piece));
  }
  return out;
}

template <typename R>
void CopyRange(R* dst, const R& src, std::size_t begin, std::size_t end, std::size_t per_row) {
  dst->Reserve(static_cast<int>((end - begin) * per_row));
  for (std::size_t i = begin * per_row; i < end * per_row; ++i) dst->Add(src.Get(static_cast<int>(i)));
}

template <typename R>
void CopyStrings(R* dst, const R& src, std::size_t begin, std::size_t end) {
  for (std::size_t i = begin; i < end; ++i) *dst->Add() = src.Get(static_cast<int>(i));
}

}  // namespace

// ---------------------------------------------------------------------------------------------

std::string Principal::Actor() const {
  return kind == Kind::kDevice ? "device:" + device_id : "user:" + std::to_string(user_id);
}

bool IsRateLimited(const Status& status) {
  return status.code() == StatusCode::kResourceExhausted &&
         std::string_view(status.message()).substr(0, kRateLimitedPrefix.size()) ==
             kRateLimitedPrefix;
}

bool IsChunkConflict(const Status& status) {
  return status.code() == StatusCode::kFailedPrecondition &&
         status.message().find(kConflictMarker) != std::string::npos;
}

std::string ErrorKind(const Status& status) {
  if (IsChunkConflict(status)) return "chunk_conflict";
  switch (status.code()) {
    case StatusCode::kOk: return "ok";
    case StatusCode::kInvalidArgument: return "invalid_argument";
    case StatusCode::kUnauthenticated: return "unauthenticated";
    case StatusCode::kPermissionDenied: return "permission_denied";
    case StatusCode::kAlreadyExists: return "already_exists";
    case StatusCode::kFailedPrecondition: return "failed_precondition";
    case StatusCode::kNotFound: return "not_found";
    case StatusCode::kResourceExhausted: return IsRateLimited(status) ? "rate_limited" : "too_large";
    case StatusCode::kUnavailable: return "unavailable";
    case StatusCode::kCancelled: return "cancelled";
    default: return "internal";
  }
}

struct Ingest::SessionState {
  std::mutex mu;
  std::string session_id;
  std::string device_id;
  std::string patient_id;
  v1::SessionMetadata metadata;
  bool complete = false;
  bool ranges_loaded = false;
  // stream key -> seq -> [t_first, t_last] of every stored chunk with rows and time.
  std::map<std::string, std::map<std::uint64_t, std::pair<double, double>>> ranges;
};

struct Ingest::Prepared {
  std::shared_ptr<SessionState> session;
  db::ChunkRow row;
  ChunkSummary summary;
};

Ingest::Ingest(db::Pool* pool, IngestOptions options, GatewayMetrics* metrics)
    : pool_(pool),
      options_(options),
      metrics_(metrics),
      limiter_(options.rate_limit,
               options.rate_burst > 0 ? options.rate_burst : std::max(1.0, 2.0 * options.rate_limit)) {}

Ingest::~Ingest() = default;

void Ingest::CountError(const Status& status) const {
  if (metrics_ != nullptr && !status.ok()) metrics_->Error(ErrorKind(status)).Increment();
}

StatusOr<Principal> Ingest::Authenticate(std::string_view authorization) const {
  constexpr std::string_view kBearer = "bearer ";
  if (authorization.empty()) {
    return Unauthenticated("missing 'authorization: Bearer <token>'");
  }
  std::string prefix(authorization.substr(0, kBearer.size()));
  std::transform(prefix.begin(), prefix.end(), prefix.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (prefix != kBearer) return Unauthenticated("authorization: expected 'Bearer <token>'");
  std::string_view token = authorization.substr(kBearer.size());
  while (!token.empty() && token.front() == ' ') token.remove_prefix(1);
  while (!token.empty() && (token.back() == ' ' || token.back() == '\r')) token.remove_suffix(1);
  if (token.empty()) return Unauthenticated("authorization: empty token");

  AMBULO_ASSIGN_OR_RETURN(auto conn, pool_->Acquire());
  auto device = db::AuthenticateDevice(*conn, token);
  if (device.ok()) {
    Principal p;
    p.kind = Principal::Kind::kDevice;
    p.device_id = device->device_id;
    p.patient_id = device->patient_id;
    return p;
  }
  if (device.status().code() != StatusCode::kUnauthenticated) return device.status();
  auto user = db::AuthenticateUser(*conn, token);
  if (user.ok()) {
    Principal p;
    p.kind = Principal::Kind::kUser;
    p.user_id = user->user_id;
    p.admin = user->role == db::Role::kAdmin;
    return p;
  }
  if (user.status().code() != StatusCode::kUnauthenticated) return user.status();
  return Unauthenticated("invalid or revoked token");
}

Status Ingest::CheckRate(const Principal& principal) {
  if (principal.kind != Principal::Kind::kDevice || !limiter_.enabled()) return Status::Ok();
  if (limiter_.Allow(principal.device_id, MonotonicSeconds())) return Status::Ok();
  Status s(StatusCode::kResourceExhausted,
           std::string(kRateLimitedPrefix) + " exceeded for device " + principal.device_id + ": " +
               std::to_string(limiter_.rate()) + " requests/s (--rate-limit); retry later");
  CountError(s);
  return s;
}

Status Ingest::CheckOwner(const Principal& principal, const SessionState& s) const {
  if (principal.kind == Principal::Kind::kUser) {
    if (principal.admin) return Status::Ok();
    return PermissionDenied("session " + s.session_id + ": users need the admin role here");
  }
  if (s.device_id != principal.device_id) {
    return PermissionDenied("session " + s.session_id + " belongs to another device");
  }
  return Status::Ok();
}

StatusOr<std::shared_ptr<Ingest::SessionState>> Ingest::LoadSession(std::string_view raw_id) {
  const std::string session_id = CanonicalId(raw_id);
  {
    std::lock_guard<std::mutex> lock(mu_);
    auto it = sessions_.find(session_id);
    if (it != sessions_.end()) return it->second;
  }
  if (!IsUuid(session_id)) {
    return InvalidArgument("session_id: not a UUID: '" + session_id + "'");
  }
  AMBULO_ASSIGN_OR_RETURN(auto conn, pool_->Acquire());
  auto status = db::GetSessionStatus(*conn, session_id);
  if (!status.ok()) {
    if (status.status().code() == StatusCode::kNotFound) {
      return motion::NotFound("session " + std::string(session_id) +
                              " not found: send begin (or PUT session.json) first");
    }
    return status.status();
  }
  auto state = std::make_shared<SessionState>();
  state->session_id = status->session_id;
  state->device_id = status->device_id;
  state->patient_id = status->patient_id;
  state->complete = status->state == "complete";
  state->ranges_loaded = status->held_seqs.empty();
  auto meta = fmt::ParseSessionJson(status->metadata_json);
  if (!meta.ok()) {
    return motion::Internal("session " + std::string(session_id) +
                            ": stored metadata unreadable: " + meta.status().message());
  }
  state->metadata = fmt::ToProto(*meta);
  std::lock_guard<std::mutex> lock(mu_);
  if (sessions_.size() >= options_.session_cache_size) {
    for (auto it = sessions_.begin(); it != sessions_.end();) {
      it = it->second.use_count() == 1 ? sessions_.erase(it) : std::next(it);
      if (sessions_.size() < options_.session_cache_size / 2) break;
    }
  }
  auto [it, inserted] = sessions_.try_emplace(state->session_id, state);
  return it->second;
}

Status Ingest::LoadRanges(SessionState& s) {
  if (s.ranges_loaded) return Status::Ok();
  AMBULO_ASSIGN_OR_RETURN(auto conn, pool_->Acquire());
  s.ranges.clear();
  AMBULO_RETURN_IF_ERROR(db::ForEachChunk(*conn, s.session_id, [&](const db::StoredChunk& c) {
    if (c.n_frames > 0 && c.stream != "labels") {
      s.ranges[StreamKey(c.stream, c.sensor_id)][c.seq] = {c.t_start, c.t_end};
    }
    return Status::Ok();
  }));
  s.ranges_loaded = true;
  return Status::Ok();
}

// ---------------------------------------------------------------------------------------------

Status Ingest::Begin(const Principal& principal, v1::SessionMetadata metadata) {
  Status result = [&]() -> Status {
    if (principal.kind != Principal::Kind::kDevice) {
      return PermissionDenied("begin: only device tokens upload sessions");
    }
    AMBULO_RETURN_IF_ERROR(ValidateMetadata(metadata));
    if (metadata.patient_id() != principal.patient_id) {
      return PermissionDenied("metadata.patient_id: device " + principal.device_id +
                              " belongs to patient '" + principal.patient_id + "', not '" +
                              metadata.patient_id() + "'");
    }
    metadata.set_device_id(principal.device_id);
    auto meta = fmt::FromProto(metadata);
    if (!meta.ok()) return WithPrefix("metadata: ", meta.status());
    db::SessionBegin begin;
    begin.session_id = metadata.session_id();
    begin.patient_id = metadata.patient_id();
    begin.device_id = principal.device_id;
    begin.start_time = metadata.start_time();
    begin.metadata_json = fmt::SessionJsonText(*meta);
    AMBULO_ASSIGN_OR_RETURN(auto conn, pool_->Acquire());
    Status s = db::BeginSession(*conn, begin);
    if (s.code() == StatusCode::kAlreadyExists) {
      return {StatusCode::kAlreadyExists,
              "session " + begin.session_id + " already exists for another device or patient"};
    }
    if (s.code() == StatusCode::kFailedPrecondition) {
      return {s.code(), "session " + begin.session_id +
                            ": begun before with different metadata or start time (" +
                            s.message() + ")"};
    }
    return s;
  }();
  CountError(result);
  return result;
}

StatusOr<std::shared_ptr<Ingest::Prepared>> Ingest::Prepare(const Principal& principal,
                                                            const v1::Chunk& chunk) {
  auto run = [&]() -> StatusOr<std::shared_ptr<Prepared>> {
    if (principal.kind != Principal::Kind::kDevice) {
      return PermissionDenied("only device tokens upload chunks");
    }
    if (chunk.payload().size() > options_.max_message_bytes) {
      return TooLarge("payload of " + std::to_string(chunk.payload().size()) +
                      " bytes exceeds --max-message-bytes " +
                      std::to_string(options_.max_message_bytes));
    }
    if (chunk.seq() > static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max())) {
      return InvalidArgument("seq: out of range");
    }
    AMBULO_RETURN_IF_ERROR(VerifyChunkHash(chunk));
    AMBULO_ASSIGN_OR_RETURN(auto session, LoadSession(chunk.session_id()));
    AMBULO_RETURN_IF_ERROR(CheckOwner(principal, *session));
    v1::ChunkPayload payload;
    if (!payload.ParseFromString(chunk.payload())) {
      return InvalidArgument("payload: not a serialized ambulo.v1.ChunkPayload");
    }
    AMBULO_ASSIGN_OR_RETURN(ChunkSummary summary,
                            ValidateChunkPayload(payload, session->metadata,
                                                 options_.max_samples_per_chunk));
    auto encoded = fmt::EncodeChunk(payload);
    if (!encoded.ok()) return WithPrefix("encode: ", encoded.status());
    auto p = std::make_shared<Prepared>();
    p->session = std::move(session);
    p->row.seq = chunk.seq();
    p->row.stream = summary.stream;
    p->row.sensor_id = summary.sensor_id;
    p->row.t_start = summary.t_first;
    p->row.t_end = summary.t_last;
    p->row.n_frames = static_cast<std::int32_t>(summary.rows);
    p->row.content_sha256 = chunk.content_sha256();
    p->row.data = std::move(encoded).value();
    p->summary = std::move(summary);
    return p;
  };
  auto result = run();
  if (!result.ok()) {
    Status s = WithPrefix("chunk " + std::to_string(chunk.seq()) + ": ", result.status());
    CountError(s);
    if (metrics_ != nullptr) metrics_->chunks_rejected().Increment();
    return s;
  }
  return result;
}

StatusOr<StoreOutcome> Ingest::StorePrepared(const Principal& principal,
                                             std::string_view session_id,
                                             std::vector<std::shared_ptr<Prepared>> batch) {
  StoreOutcome out;
  if (batch.empty()) return out;
  std::shared_ptr<SessionState> session = batch.front()->session;
  for (const auto& p : batch) {
    if (p->session != session || session->session_id != CanonicalId(session_id)) {
      return InvalidArgument("chunk " + std::to_string(p->row.seq) +
                             ": session_id differs from the upload's session " +
                             std::string(session_id));
    }
  }
  AMBULO_RETURN_IF_ERROR(CheckOwner(principal, *session));

  std::lock_guard<std::mutex> lock(session->mu);
  Status error = LoadRanges(*session);
  if (!error.ok()) {
    CountError(error);
    return error;
  }
  // Cross-chunk time order: check each chunk against the stored (and earlier accepted) chunks of
  // its stream; store the valid prefix and report the first offender.
  std::vector<db::ChunkRow> rows;
  std::vector<const Prepared*> accepted;
  std::set<std::pair<std::string, std::uint64_t>> tentative;
  for (const auto& p : batch) {
    const ChunkSummary& s = p->summary;
    if (s.has_time && s.rows > 0 && s.stream != "labels") {
      auto& stream = session->ranges[StreamKey(s.stream, s.sensor_id)];
      const std::uint64_t seq = p->row.seq;
      if (stream.find(seq) == stream.end()) {
        auto next = stream.upper_bound(seq);
        if (next != stream.begin()) {
          auto prev = std::prev(next);
          if (prev->second.second > s.t_first) {
            error = InvalidArgument(
                "chunk " + std::to_string(seq) + ": " + s.Name() +
                ": time goes backwards across chunks (starts at t=" + std::to_string(s.t_first) +
                " s, before chunk " + std::to_string(prev->first) + " ends at t=" +
                std::to_string(prev->second.second) + " s)");
          }
        }
        if (error.ok() && next != stream.end() && s.t_last > next->second.first) {
          error = InvalidArgument(
              "chunk " + std::to_string(seq) + ": " + s.Name() +
              ": time goes backwards across chunks (ends at t=" + std::to_string(s.t_last) +
              " s, after chunk " + std::to_string(next->first) + " starts at t=" +
              std::to_string(next->second.first) + " s)");
        }
        if (!error.ok()) break;
        stream[seq] = {s.t_first, s.t_last};
        tentative.emplace(StreamKey(s.stream, s.sensor_id), seq);
      }
    }
    rows.push_back(std::move(p->row));  // the batch is ours; seq stays readable
    accepted.push_back(p.get());
  }
  auto undo = [&] {
    for (const auto& [key, seq] : tentative) session->ranges[key].erase(seq);
  };

  if (!rows.empty()) {
    auto conn = pool_->Acquire();
    if (!conn.ok()) {
      undo();
      CountError(conn.status());
      return conn.status();
    }
    auto stored = db::StoreChunks(**conn, session_id, rows);
    if (!stored.ok()) {
      undo();
      // The cache may be stale (another process wrote the session); reload it next time.
      session->ranges_loaded = false;
      CountError(stored.status());
      return stored.status();
    }
    std::string conflict;
    for (std::size_t i = 0; i < rows.size(); ++i) {
      const auto& p = *accepted[i];
      const std::uint64_t seq = rows[i].seq;
      const auto key = std::make_pair(StreamKey(p.summary.stream, p.summary.sensor_id), seq);
      switch (stored->outcomes[i]) {
        case db::ChunkOutcome::kStored:
          out.acknowledged.push_back(seq);
          break;
        case db::ChunkOutcome::kDuplicate:
          out.duplicates.push_back(seq);
          if (tentative.count(key) != 0) session->ranges_loaded = false;
          break;
        case db::ChunkOutcome::kConflict:
          if (tentative.count(key) != 0) session->ranges[key.first].erase(key.second);
          if (conflict.empty()) {
            conflict = "chunk " + std::to_string(seq) + ": " + std::string(kConflictMarker) +
                       " (a chunk's content may not change; use a new session id)";
          }
          break;
      }
    }
    out.frames_stored = static_cast<std::uint64_t>(stored->frames_stored);
    out.bytes_stored = static_cast<std::uint64_t>(stored->bytes_stored);
    if (metrics_ != nullptr) {
      metrics_->chunks_stored().Increment(static_cast<double>(out.acknowledged.size()));
      metrics_->chunks_duplicate().Increment(static_cast<double>(out.duplicates.size()));
      metrics_->frames().Increment(static_cast<double>(out.frames_stored));
      metrics_->bytes().Increment(static_cast<double>(out.bytes_stored));
    }
    if (!conflict.empty() && error.ok()) error = {StatusCode::kFailedPrecondition, conflict};
  }
  if (!error.ok()) {
    CountError(error);
    if (metrics_ != nullptr) metrics_->chunks_rejected().Increment();
    return error;
  }
  return out;
}

StatusOr<StoreOutcome> Ingest::StoreChunks(const Principal& principal, std::string_view session_id,
                                           std::span<const v1::Chunk> chunks) {
  std::vector<std::shared_ptr<Prepared>> batch;
  batch.reserve(chunks.size());
  for (const auto& c : chunks) {
    if (c.session_id() != session_id) {
      Status s = InvalidArgument("chunk " + std::to_string(c.seq()) + ": session_id '" +
                                 c.session_id() + "' differs from '" + std::string(session_id) +
                                 "'");
      CountError(s);
      return s;
    }
    AMBULO_ASSIGN_OR_RETURN(auto p, Prepare(principal, c));
    batch.push_back(std::move(p));
  }
  return StorePrepared(principal, session_id, std::move(batch));
}

StatusOr<FinishOutcome> Ingest::Finish(const Principal& principal, std::string_view session_id,
                                       std::uint64_t total_chunks) {
  auto run = [&]() -> StatusOr<FinishOutcome> {
    AMBULO_ASSIGN_OR_RETURN(auto session, LoadSession(session_id));
    AMBULO_RETURN_IF_ERROR(CheckOwner(principal, *session));
    if (total_chunks == 0) return InvalidArgument("finish.total_chunks: must be > 0");
    AMBULO_ASSIGN_OR_RETURN(auto conn, pool_->Acquire());
    auto r = db::FinishSession(*conn, session_id, total_chunks);
    if (!r.ok()) return WithPrefix("finish: ", r.status());
    FinishOutcome out;
    out.complete = r->complete;
    out.missing = r->missing;
    out.job_id = r->job_id;
    if (r->newly_completed) {
      std::lock_guard<std::mutex> lock(session->mu);
      session->complete = true;
      if (metrics_ != nullptr) metrics_->sessions_completed().Increment();
      Status audit = db::RecordAudit(
          *conn, principal.Actor(), "session.complete", session->patient_id,
          "{\"session_id\":" + JsonString(session_id) +
              ",\"total_chunks\":" + std::to_string(total_chunks) + "}");
      if (!audit.ok()) services::LogWarn("audit failed", {{"error", audit.message()}});
      services::LogInfo("session complete", {{"session_id", std::string(session_id)},
                                             {"job_id", r->job_id},
                                             {"device_id", principal.device_id}});
    }
    return out;
  };
  auto result = run();
  if (!result.ok()) CountError(result.status());
  return result;
}

StatusOr<v1::UploadStatus> Ingest::GetStatus(const Principal& principal,
                                             std::string_view session_id) {
  auto run = [&]() -> StatusOr<v1::UploadStatus> {
    if (!IsUuid(session_id)) {
      return InvalidArgument("session_id: not a UUID: '" + std::string(session_id) + "'");
    }
    AMBULO_ASSIGN_OR_RETURN(auto conn, pool_->Acquire());
    v1::UploadStatus out;
    out.set_session_id(std::string(session_id));
    auto s = db::GetSessionStatus(*conn, session_id);
    if (!s.ok()) {
      if (s.status().code() != StatusCode::kNotFound) return s.status();
      out.set_state("unknown");
      return out;
    }
    SessionState owner;
    owner.session_id = s->session_id;
    owner.device_id = s->device_id;
    AMBULO_RETURN_IF_ERROR(CheckOwner(principal, owner));
    out.set_patient_id(s->patient_id);
    out.set_state(s->state);
    for (auto seq : s->held_seqs) out.add_held_seqs(seq);
    out.set_frames(s->frames);
    out.set_bytes_stored(s->bytes_stored);
    out.set_total_chunks(s->total_chunks);
    out.set_job_state(s->job_state);
    out.set_job_error(s->job_error);
    return out;
  };
  auto result = run();
  if (!result.ok()) CountError(result.status());
  return result;
}

Status Ingest::Export(const Principal& principal, std::string_view session_id,
                      const std::function<bool(const v1::ExportSessionResponse&)>& emit) {
  Status result = [&]() -> Status {
    if (!principal.admin) return PermissionDenied("export: requires an admin token");
    AMBULO_ASSIGN_OR_RETURN(auto session, LoadSession(session_id));
    AMBULO_ASSIGN_OR_RETURN(auto conn, pool_->Acquire());
    AMBULO_RETURN_IF_ERROR(db::RecordAudit(*conn, principal.Actor(), "session.export",
                                           session->patient_id,
                                           "{\"session_id\":" + JsonString(session_id) + "}"));
    v1::ExportSessionResponse head;
    *head.mutable_metadata() = session->metadata;
    if (!emit(head)) return {StatusCode::kCancelled, "export: client went away"};
    return db::ForEachChunk(*conn, session_id, [&](const db::StoredChunk& c) -> Status {
      auto payload = fmt::DecodeChunk(c.data);
      if (!payload.ok()) {
        return {StatusCode::kDataLoss,
                "chunk " + std::to_string(c.seq) + ": cannot decode: " + payload.status().message()};
      }
      v1::ExportSessionResponse r;
      *r.mutable_payload() = std::move(payload).value();
      if (!emit(r)) return {StatusCode::kCancelled, "export: client went away"};
      return Status::Ok();
    });
  }();
  CountError(result);
  return result;
}

StatusOr<v1::CreateDeviceResponse> Ingest::CreateDevice(const Principal& principal,
                                                        const v1::CreateDeviceRequest& request) {
  auto run = [&]() -> StatusOr<v1::CreateDeviceResponse> {
    if (!principal.admin) return PermissionDenied("CreateDevice: requires an admin token");
    if (request.patient_id().empty()) return InvalidArgument("patient_id: missing");
    db::NewDevice nd;
    nd.patient_id = request.patient_id();
    nd.device_id = request.device_id();
    nd.study_id = request.study_id();
    nd.timezone = request.timezone();
    AMBULO_ASSIGN_OR_RETURN(auto conn, pool_->Acquire());
    AMBULO_ASSIGN_OR_RETURN(auto tx, db::Transaction::Begin(*conn));
    AMBULO_ASSIGN_OR_RETURN(auto creds, db::CreateDevice(*conn, nd));
    AMBULO_RETURN_IF_ERROR(db::RecordAudit(*conn, principal.Actor(), "device.create",
                                           creds.patient_id,
                                           "{\"device_id\":" + JsonString(creds.device_id) + "}"));
    AMBULO_RETURN_IF_ERROR(tx.Commit());
    v1::CreateDeviceResponse out;
    out.set_device_id(creds.device_id);
    out.set_patient_id(creds.patient_id);
    out.set_token(creds.token);
    return out;
  };
  auto result = run();
  if (!result.ok()) CountError(result.status());
  return result;
}

// ---------------------------------------------------------------------------------------------
// HTTP file uploads

StatusOr<StoreOutcome> Ingest::PutFile(const Principal& principal, std::string_view session_id,
                                       std::string_view file, std::string_view body) {
  const std::string name(file);
  if (file == "session.json") {
    auto meta = fmt::ParseSessionJson(body);
    if (!meta.ok()) {
      Status s = WithPrefix(meta.status().message().rfind("session.json", 0) == 0
                                ? ""
                                : "session.json: ",
                            meta.status());
      CountError(s);
      return s;
    }
    v1::SessionMetadata m = fmt::ToProto(*meta);
    if (m.session_id() != session_id) {
      Status s = InvalidArgument("session.json: session_id '" + m.session_id() +
                                 "' differs from the URL's '" + std::string(session_id) + "'");
      CountError(s);
      return s;
    }
    AMBULO_RETURN_IF_ERROR(WithPrefix("session.json: ", Begin(principal, std::move(m))));
    return StoreOutcome{};
  }

  auto session_or = LoadSession(session_id);
  if (!session_or.ok()) {
    CountError(session_or.status());
    return session_or.status();
  }
  auto session = *session_or;
  {
    Status s = CheckOwner(principal, *session);
    if (!s.ok()) {
      CountError(s);
      return s;
    }
  }
  const auto& meta = session->metadata;
  const std::size_t rows = options_.max_samples_per_chunk;
  std::int64_t slot = -1;
  std::vector<v1::ChunkPayload> pieces;
  auto fail = [&](Status s) -> Status {
    CountError(s);
    return s;
  };
  auto check = [&](const Status& s) -> Status {
    return s.ok() ? s : Status(s.code(), name + ": " + WithCsvLine(s.message()));
  };

  if (name.rfind("imu/", 0) == 0 && name.size() > 8 && name.substr(name.size() - 4) == ".csv") {
    const std::string sensor_id = name.substr(4, name.size() - 8);
    const v1::SensorInfo* sensor = nullptr;
    for (int i = 0; i < meta.sensors_size(); ++i) {
      if (meta.sensors(i).id() == sensor_id) {
        sensor = &meta.sensors(i);
        slot = i;
      }
    }
    if (sensor == nullptr) {
      return fail(InvalidArgument(name + ": unknown sensor '" + sensor_id +
                                  "' (not in session.json)"));
    }
    auto imu = fmt::ParseImuCsv(body, name);
    if (!imu.ok()) return fail(imu.status());
    imu->sensor_id = sensor_id;
    imu->location = sensor->location();
    imu->rate_hz = sensor->rate_hz();
    if (Status s = check(motion::ValidateImu(*imu)); !s.ok()) return fail(s);
    const v1::ImuBlock block = fmt::ToProto(*imu);
    const std::size_t channels = static_cast<std::size_t>(imu->layout.num_channels());
    for (auto& b : SplitRows(block, imu->t.size(), rows,
                             [&](v1::ImuBlock& dst, const v1::ImuBlock& src, std::size_t b0,
                                 std::size_t b1) {
                               dst.set_sensor_id(src.sensor_id());
                               dst.set_has_mag(src.has_mag());
                               dst.set_has_quat(src.has_quat());
                               CopyRange(dst.mutable_t(), src.t(), b0, b1, 1);
                               CopyRange(dst.mutable_values(), src.values(), b0, b1, channels);
                             })) {
      *pieces.emplace_back().mutable_imu() = std::move(b);
    }
  } else {
    const auto* it = std::find(std::begin(kFileStreams), std::end(kFileStreams),
                               name.substr(0, name.find('.')));
    if (it == std::end(kFileStreams) || name != std::string(*it) + ".csv") {
      return fail({StatusCode::kNotFound,
                   "unknown session file '" + name +
                       "' (expected session.json, imu/<sensor>.csv, wifi.csv, audio.csv, "
                       "skeleton.csv, hand.csv or labels.csv)"});
    }
    slot = meta.sensors_size() + (it - std::begin(kFileStreams));
    const std::string stream(*it);
    motion::Session shell;
    shell.meta.format = meta.format();
    shell.meta.session_id = meta.session_id();
    shell.meta.patient_id = meta.patient_id();
    motion::ImuStream empty;
    empty.sensor_id = meta.sensors(0).id();
    empty.location = meta.sensors(0).location();
    shell.imus.push_back(empty);
    if (stream == "wifi") {
      auto wifi = fmt::ParseWifiCsv(body);
      if (!wifi.ok()) return fail(wifi.status());
      shell.wifi = *wifi;
      if (Status s = motion::ValidateSession(shell); !s.ok()) {
        return fail(Status(s.code(), WithCsvLine(s.message())));
      }
      for (auto& b : SplitRows(fmt::ToProto(*wifi), wifi->size(), rows,
                               [](v1::WifiBlock& dst, const v1::WifiBlock& src, std::size_t b0,
                                  std::size_t b1) {
                                 CopyRange(dst.mutable_t(), src.t(), b0, b1, 1);
                                 CopyStrings(dst.mutable_bssid(), src.bssid(), b0, b1);
                                 CopyRange(dst.mutable_rssi_dbm(), src.rssi_dbm(), b0, b1, 1);
                               })) {
        *pieces.emplace_back().mutable_wifi() = std::move(b);
      }
    } else if (stream == "audio") {
      auto audio = fmt::ParseAudioCsv(body);
      if (!audio.ok()) return fail(audio.status());
      shell.audio = *audio;
      if (Status s = motion::ValidateSession(shell); !s.ok()) {
        return fail(Status(s.code(), WithCsvLine(s.message())));
      }
      const std::size_t width = audio->names.size();
      for (auto& b : SplitRows(fmt::ToProto(*audio), audio->t.size(), rows,
                               [width](v1::AudioBlock& dst, const v1::AudioBlock& src,
                                       std::size_t b0, std::size_t b1) {
                                 *dst.mutable_names() = src.names();
                                 CopyRange(dst.mutable_t(), src.t(), b0, b1, 1);
                                 CopyRange(dst.mutable_values(), src.values(), b0, b1, width);
                               })) {
        *pieces.emplace_back().mutable_audio() = std::move(b);
      }
    } else if (stream == "skeleton") {
      auto sk = fmt::ParseSkeletonCsv(body);
      if (!sk.ok()) return fail(sk.status());
      shell.skeleton = *sk;
      if (Status s = motion::ValidateSession(shell); !s.ok()) {
        return fail(Status(s.code(), WithCsvLine(s.message())));
      }
      for (auto& b : SplitRows(fmt::ToProto(*sk), sk->size(), rows,
                               [](v1::SkeletonBlock& dst, const v1::SkeletonBlock& src,
                                  std::size_t b0, std::size_t b1) {
                                 CopyRange(dst.mutable_t(), src.t(), b0, b1, 1);
                                 CopyStrings(dst.mutable_joint(), src.joint(), b0, b1);
                                 CopyRange(dst.mutable_position(), src.position(), b0, b1, 3);
                                 CopyRange(dst.mutable_orientation(), src.orientation(), b0, b1, 4);
                                 CopyRange(dst.mutable_tracking(), src.tracking(), b0, b1, 1);
                                 CopyRange(dst.mutable_hand_state(), src.hand_state(), b0, b1, 1);
                               })) {
        *pieces.emplace_back().mutable_skeleton() = std::move(b);
      }
    } else if (stream == "hand") {
      auto hand = fmt::ParseHandCsv(body);
      if (!hand.ok()) return fail(hand.status());
      shell.hand = *hand;
      if (Status s = motion::ValidateSession(shell); !s.ok()) {
        return fail(Status(s.code(), WithCsvLine(s.message())));
      }
      for (auto& b : SplitRows(fmt::ToProto(*hand), hand->size(), rows,
                               [](v1::HandBlock& dst, const v1::HandBlock& src, std::size_t b0,
                                  std::size_t b1) {
                                 CopyRange(dst.mutable_t(), src.t(), b0, b1, 1);
                                 CopyRange(dst.mutable_position(), src.position(), b0, b1, 3);
                                 CopyRange(dst.mutable_confidence(), src.confidence(), b0, b1, 1);
                               })) {
        *pieces.emplace_back().mutable_hand() = std::move(b);
      }
    } else {
      auto labels = fmt::ParseLabelsCsv(body);
      if (!labels.ok()) return fail(labels.status());
      shell.labels = *labels;
      if (Status s = motion::ValidateSession(shell); !s.ok()) {
        return fail(Status(s.code(), WithCsvLine(s.message())));
      }
      v1::LabelBlock block;
      for (const auto& l : *labels) *block.add_labels() = fmt::ToProto(l);
      *pieces.emplace_back().mutable_labels() = std::move(block);
    }
  }

  if (pieces.size() > kSeqsPerFile) {
    return fail(TooLarge(name + ": " + std::to_string(pieces.size()) + " chunks of " +
                         std::to_string(rows) + " rows exceed the " +
                         std::to_string(kSeqsPerFile) +
                         " chunks allowed per file; upload it as protobuf chunks instead"));
  }
  std::vector<v1::Chunk> chunks(pieces.size());
  for (std::size_t k = 0; k < pieces.size(); ++k) {
    auto& c = chunks[k];
    c.set_session_id(std::string(session_id));
    c.set_seq(static_cast<std::uint64_t>(slot) * kSeqsPerFile + k);
    pieces[k].SerializeToString(c.mutable_payload());
    c.set_content_sha256(storage::db::Sha256(c.payload()));
  }
  auto stored = StoreChunks(principal, session_id, chunks);
  if (!stored.ok()) return Status(stored.status().code(), name + ": " + stored.status().message());
  return stored;
}

StatusOr<FinishOutcome> Ingest::FinishFiles(const Principal& principal,
                                            std::string_view session_id) {
  auto session_or = LoadSession(session_id);
  if (!session_or.ok()) {
    CountError(session_or.status());
    return session_or.status();
  }
  auto session = *session_or;
  if (Status s = CheckOwner(principal, *session); !s.ok()) {
    CountError(s);
    return s;
  }
  std::vector<std::uint64_t> held;
  {
    auto conn = pool_->Acquire();
    if (!conn.ok()) return conn.status();
    auto h = db::HeldSeqs(**conn, session_id);
    if (!h.ok()) return h.status();
    held = std::move(h).value();
  }
  const std::set<std::uint64_t> held_set(held.begin(), held.end());
  const auto& meta = session->metadata;
  for (int i = 0; i < meta.sensors_size(); ++i) {
    if (held_set.count(static_cast<std::uint64_t>(i) * kSeqsPerFile) == 0) {
      Status s(StatusCode::kFailedPrecondition,
               "imu/" + meta.sensors(i).id() + ".csv: not uploaded (every sensor of "
               "session.json needs its file before :finish)");
      CountError(s);
      return s;
    }
  }
  const std::uint64_t total =
      static_cast<std::uint64_t>(meta.sensors_size() + std::size(kFileStreams)) * kSeqsPerFile;
  if (!held.empty() && held.back() >= total) {
    Status s(StatusCode::kFailedPrecondition,
             "session " + std::string(session_id) +
                 " holds chunks outside the file layout; finish it with UploadFinish");
    CountError(s);
    return s;
  }
  // Unused seqs of each file block hold an empty labels chunk (no rows, no time).
  v1::ChunkPayload filler;
  filler.mutable_labels();
  std::string filler_bytes;
  filler.SerializeToString(&filler_bytes);
  const std::string filler_hash = storage::db::Sha256(filler_bytes);
  std::vector<v1::Chunk> fill;
  for (std::uint64_t seq = 0; seq < total; ++seq) {
    if (held_set.count(seq) != 0) continue;
    auto& c = fill.emplace_back();
    c.set_session_id(std::string(session_id));
    c.set_seq(seq);
    c.set_payload(filler_bytes);
    c.set_content_sha256(filler_hash);
  }
  if (!fill.empty()) {
    auto stored = StoreChunks(principal, session_id, fill);
    if (!stored.ok()) return stored.status();
  }
  return Finish(principal, session_id, total);
}

StatusOr<std::int64_t> Ingest::QueueDepth() {
  AMBULO_ASSIGN_OR_RETURN(auto conn, pool_->Acquire());
  return db::QueueDepth(*conn);
}

}  // namespace ambulo::gateway
