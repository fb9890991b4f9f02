#include "clients/upload.h"

#include <algorithm>
#include <set>
#include <thread>

#include "ambulo/v1/ingest.grpc.pb.h"
#include "clients/gateway_client.h"
#include "storage/format/proto_convert.h"

namespace ambulo::cli {
namespace {

namespace v1 = ambulo::v1;
using Clock = std::chrono::steady_clock;

std::uint64_t Fnv1a(const std::string& s) {
  std::uint64_t h = 0xcbf29ce484222325ULL;
  for (unsigned char c : s) {
    h ^= c;
    h *= 0x100000001b3ULL;
  }
  return h;
}

// Keeps the written bytes under a rate by sleeping.
class Throttle {
 public:
  explicit Throttle(double bytes_per_second) : rate_(bytes_per_second), start_(Clock::now()) {}
  void Sent(std::uint64_t bytes) {
    if (rate_ <= 0.0) return;
    sent_ += bytes;
    const auto due = start_ + std::chrono::duration_cast<Clock::duration>(
                                  std::chrono::duration<double>(static_cast<double>(sent_) / rate_));
    std::this_thread::sleep_until(due);
  }

 private:
  double rate_;
  Clock::time_point start_;
  std::uint64_t sent_ = 0;
};

}  // namespace

std::chrono::milliseconds BackoffDelay(const UploadOptions& options, int attempt,
                                       std::uint64_t salt) {
  double ms = static_cast<double>(options.initial_backoff.count());
  for (int i = 2; i < attempt && ms < static_cast<double>(options.max_backoff.count()); ++i) {
    ms *= 2.0;
  }
  ms = std::min(ms, static_cast<double>(options.max_backoff.count()));
  // ±20 % jitter so that many devices retrying together spread out.
  const std::uint64_t h = (salt ^ static_cast<std::uint64_t>(attempt)) * 0x9e3779b97f4a7c15ULL;
  const double jitter = 0.8 + 0.4 * static_cast<double>(h >> 11) * 0x1.0p-53;
  return std::chrono::milliseconds(static_cast<std::int64_t>(ms * jitter));
}

motion::StatusOr<UploadResult> UploadSession(const motion::Session& session,
                                             const UploadOptions& options) {
  const ChunkPlan plan = PlanChunks(session, options.chunk_frames);
  UploadResult result;
  result.session_id = session.meta.session_id;
  result.frames = plan.imu_frames;
  result.chunks_total = plan.chunks.size();

  auto stub = v1::IngestService::NewStub(MakeChannel(options.gateway));
  const v1::SessionMetadata metadata = storage::format::ToProto(session.meta);
  const std::uint64_t salt = Fnv1a(session.meta.session_id);
  std::set<std::uint64_t> written;  // seqs this run wrote (in any attempt)
  Throttle throttle(options.max_bytes_per_second);
  motion::Status last_error;
  bool complete = false;

  for (int attempt = 1; attempt <= std::max(1, options.max_attempts); ++attempt) {
    result.attempts = attempt;
    if (attempt > 1) {
      const auto wait = BackoffDelay(options, attempt, salt);
      if (options.on_retry) options.on_retry(last_error, attempt, wait);
      std::this_thread::sleep_for(wait);
    }
    auto status = GetUploadStatus(*stub, options.token, session.meta.session_id);
    if (!status.ok()) {
      if (IsRetryable(status.status().code())) {
        last_error = status.status();
        continue;
      }
      return motion::Status(status.status().code(),
                            "status of " + session.meta.session_id + ": " + status.status().message());
    }
    std::set<std::uint64_t> held(status->held_seqs().begin(), status->held_seqs().end());
    if (status->state() == "complete") {
      // Held entirely (perhaps by an earlier run): nothing left to send.
      if (status->total_chunks() != 0 && status->total_chunks() != plan.chunks.size()) {
        return motion::FailedPrecondition(
            "session " + session.meta.session_id + " is complete on the server with " +
            std::to_string(status->total_chunks()) + " chunks, but this upload has " +
            std::to_string(plan.chunks.size()) + " (a different --chunk-frames?)");
      }
      complete = true;
      break;
    }

    grpc::ClientContext context;
    PrepareContext(context, options.token, options.stream_timeout);
    v1::UploadResponse response;
    auto writer = stub->Upload(&context, &response);
    v1::UploadRequest request;
    *request.mutable_begin()->mutable_metadata() = metadata;
    bool stream_ok = writer->Write(request);
    UploadProgress progress{plan.chunks.size(), held.size(), 0, attempt};
    for (const auto& c : plan.chunks) {
      if (!stream_ok) break;
      if (held.count(c.seq)) continue;
      request.Clear();
      v1::Chunk* chunk = request.mutable_chunk();
      chunk->set_session_id(session.meta.session_id);
      chunk->set_seq(c.seq);
      chunk->set_content_sha256(c.sha256);
      chunk->set_payload(c.payload);
      stream_ok = writer->Write(request);
      if (!stream_ok) break;
      if (written.insert(c.seq).second) result.bytes += c.payload.size();
      throttle.Sent(c.payload.size());
      ++progress.chunks_done;
      progress.bytes_sent = result.bytes;
      if (options.on_progress) options.on_progress(progress);
    }
    if (stream_ok) {
      request.Clear();
      request.mutable_finish()->set_session_id(session.meta.session_id);
      request.mutable_finish()->set_total_chunks(plan.chunks.size());
      stream_ok = writer->Write(request);
    }
    if (stream_ok) writer->WritesDone();
    const grpc::Status st = writer->Finish();
    if (options.on_progress) options.on_progress(progress);
    if (!st.ok()) {
      const motion::Status err = FromGrpc(st);
      if (IsRetryable(err.code())) {
        last_error = err;
        continue;
      }
      return motion::Status(err.code(), "upload of " + session.meta.session_id + ": " + err.message());
    }
    if (!response.job_id().empty()) result.job_id = response.job_id();
    if (response.complete()) {
      complete = true;
      break;
    }
    // The stream ended cleanly without completing the session (e.g. the server closed it after
    // a batch): ask again what is missing.
    last_error = motion::Status(motion::StatusCode::kUnavailable,
                                "the server did not report the session complete");
    if (attempt == std::max(1, options.max_attempts)) {
      return motion::Internal("upload of " + session.meta.session_id +
                              ": the server did not complete the session after " +
                              std::to_string(attempt) + " attempts");
    }
    continue;
  }
  if (!complete) {
    // The last attempt may have completed despite its error (e.g. the response was lost).
    auto status = GetUploadStatus(*stub, options.token, session.meta.session_id);
    if (!status.ok() || status->state() != "complete") {
      const motion::Status& why = last_error.ok() ? status.status() : last_error;
      return motion::Status(why.code(), "upload of " + session.meta.session_id + " gave up after " +
                                            std::to_string(result.attempts) +
                                            " attempts: " + why.message());
    }
  }
  result.chunks_sent = written.size();
  result.chunks_skipped = plan.chunks.size() - std::min(plan.chunks.size(), written.size());
  return result;
}

}  // namespace ambulo::cli
