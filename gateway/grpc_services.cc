#include "gateway/grpc_services.h"

#include <memory>
#include <string>
#include <vector>

#include "services/common/status_convert.h"

namespace ambulo::gateway {
namespace {

using motion::Status;
using motion::StatusCode;
using services::ToGrpcStatus;
namespace v1 = ambulo::v1;

void Append(const StoreOutcome& o, v1::UploadResponse* r) {
  for (auto s : o.acknowledged) r->add_acknowledged_seqs(s);
  for (auto s : o.duplicates) r->add_duplicate_seqs(s);
  r->set_frames_stored(r->frames_stored() + o.frames_stored);
  r->set_bytes_stored(r->bytes_stored() + o.bytes_stored);
}

}  // namespace

motion::StatusOr<Principal> AuthenticateCall(Ingest& ingest, const grpc::ServerContext& context) {
  const auto& md = context.client_metadata();
  auto it = md.find("authorization");
  std::string header;
  if (it != md.end()) header.assign(it->second.data(), it->second.size());
  AMBULO_ASSIGN_OR_RETURN(Principal p, ingest.Authenticate(header));
  AMBULO_RETURN_IF_ERROR(ingest.CheckRate(p));
  return p;
}

grpc::Status IngestServiceImpl::Upload(grpc::ServerContext* context,
                                       grpc::ServerReader<v1::UploadRequest>* reader,
                                       v1::UploadResponse* response) {
  auto principal = AuthenticateCall(*ingest_, *context);
  if (!principal.ok()) return ToGrpcStatus(principal.status());
  const IngestOptions& opts = ingest_->options();

  std::string session_id;
  std::vector<std::shared_ptr<Ingest::Prepared>> pending;
  std::size_t pending_bytes = 0;
  auto flush = [&]() -> Status {
    if (pending.empty()) return Status::Ok();
    auto stored = ingest_->StorePrepared(*principal, session_id, std::move(pending));
    pending.clear();
    pending_bytes = 0;
    if (!stored.ok()) return stored.status();
    Append(*stored, response);
    return Status::Ok();
  };
  // Stores what is valid so far, then reports `error`.
  auto fail = [&](const Status& error) {
    Status f = flush();
    return ToGrpcStatus(f.ok() ? error : f);
  };

  v1::UploadRequest request;
  while (reader->Read(&request)) {
    switch (request.kind_case()) {
      case v1::UploadRequest::kBegin: {
        const std::string& id = request.begin().metadata().session_id();
        if (!session_id.empty() && id != session_id) {
          return fail(motion::InvalidArgument("begin: one session per upload stream (stream is "
                                              "for " + session_id + ")"));
        }
        if (Status s = flush(); !s.ok()) return ToGrpcStatus(s);
        if (Status s = ingest_->Begin(*principal, request.begin().metadata()); !s.ok()) {
          return ToGrpcStatus(s);
        }
        session_id = id;
        response->set_session_id(session_id);
        break;
      }
      case v1::UploadRequest::kChunk: {
        const v1::Chunk& chunk = request.chunk();
        if (session_id.empty()) {
          session_id = chunk.session_id();
          response->set_session_id(session_id);
        } else if (chunk.session_id() != session_id) {
          return fail(motion::InvalidArgument(
              "chunk " + std::to_string(chunk.seq()) + ": session_id '" + chunk.session_id() +
              "' differs from the stream's session " + session_id));
        }
        auto prepared = ingest_->Prepare(*principal, chunk);
        if (!prepared.ok()) return fail(prepared.status());
        pending_bytes += chunk.payload().size();
        pending.push_back(std::move(prepared).value());
        if (pending.size() >= opts.batch_chunks || pending_bytes >= opts.batch_bytes) {
          if (Status s = flush(); !s.ok()) return ToGrpcStatus(s);
        }
        break;
      }
      case v1::UploadRequest::kFinish: {
        const auto& finish = request.finish();
        if (session_id.empty()) {
          session_id = finish.session_id();
          response->set_session_id(session_id);
        } else if (finish.session_id() != session_id) {
          return fail(motion::InvalidArgument("finish: session_id '" + finish.session_id() +
                                              "' differs from the stream's session " + session_id));
        }
        if (Status s = flush(); !s.ok()) return ToGrpcStatus(s);
        auto done = ingest_->Finish(*principal, session_id, finish.total_chunks());
        if (!done.ok()) return ToGrpcStatus(done.status());
        response->set_complete(done->complete);
        if (done->job_id != 0) response->set_job_id(std::to_string(done->job_id));
        break;
      }
      case v1::UploadRequest::KIND_NOT_SET:
        return fail(motion::InvalidArgument("request: none of begin, chunk, finish is set"));
    }
  }
  if (Status s = flush(); !s.ok()) return ToGrpcStatus(s);
  return grpc::Status::OK;
}

grpc::Status IngestServiceImpl::GetUploadStatus(grpc::ServerContext* context,
                                                const v1::GetUploadStatusRequest* request,
                                                v1::UploadStatus* response) {
  auto principal = AuthenticateCall(*ingest_, *context);
  if (!principal.ok()) return ToGrpcStatus(principal.status());
  auto status = ingest_->GetStatus(*principal, request->session_id());
  if (!status.ok()) return ToGrpcStatus(status.status());
  *response = std::move(status).value();
  return grpc::Status::OK;
}

grpc::Status IngestServiceImpl::ExportSession(
    grpc::ServerContext* context, const v1::ExportSessionRequest* request,
    grpc::ServerWriter<v1::ExportSessionResponse>* writer) {
  auto principal = AuthenticateCall(*ingest_, *context);
  if (!principal.ok()) return ToGrpcStatus(principal.status());
  return ToGrpcStatus(ingest_->Export(*principal, request->session_id(),
                                      [&](const v1::ExportSessionResponse& r) {
                                        return !context->IsCancelled() && writer->Write(r);
                                      }));
}

grpc::Status AdminServiceImpl::CreateDevice(grpc::ServerContext* context,
                                            const v1::CreateDeviceRequest* request,
                                            v1::CreateDeviceResponse* response) {
  auto principal = AuthenticateCall(*ingest_, *context);
  if (!principal.ok()) return ToGrpcStatus(principal.status());
  auto created = ingest_->CreateDevice(*principal, *request);
  if (!created.ok()) return ToGrpcStatus(created.status());
  *response = std::move(created).value();
  return grpc::Status::OK;
}

}  // namespace ambulo::gateway
