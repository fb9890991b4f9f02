// gRPC front door: ambulo.v1.IngestService and ambulo.v1.AdminService over gateway::Ingest.
//
// Callers authenticate with `authorization: Bearer <token>` metadata. Upload streams validate each
// chunk as it arrives and store the valid ones in batches (Ingest options batch_chunks /
// batch_bytes, and always before `finish` and at the end of the stream); the response lists the
// seqs committed by this call. On an invalid message the chunks received before it are stored
// (committed), then the stream ends with the error; the client learns what is held from
// GetUploadStatus and resumes.
//
// Thread-safety: both services are safe to call from gRPC's thread pool.
#pragma once

#include "ambulo/v1/ingest.grpc.pb.h"
#include "gateway/ingest.h"

namespace ambulo::gateway {

class IngestServiceImpl final : public ambulo::v1::IngestService::Service {
 public:
  explicit IngestServiceImpl(Ingest* ingest) : ingest_(ingest) {}

  grpc::Status Upload(grpc::ServerContext* context,
                      grpc::ServerReader<ambulo::v1::UploadRequest>* reader,
                      ambulo::v1::UploadResponse* response) override;
  grpc::Status GetUploadStatus(grpc::ServerContext* context,
                               const ambulo::v1::GetUploadStatusRequest* request,
                               ambulo::v1::UploadStatus* response) override;
  grpc::Status ExportSession(grpc::ServerContext* context,
                             const ambulo::v1::ExportSessionRequest* request,
                             grpc::ServerWriter<ambulo::v1::ExportSessionResponse>* writer) override;

 private:
  Ingest* ingest_;
};

class AdminServiceImpl final : public ambulo::v1::AdminService::Service {
 public:
  explicit AdminServiceImpl(Ingest* ingest) : ingest_(ingest) {}

  grpc::Status CreateDevice(grpc::ServerContext* context,
                            const ambulo::v1::CreateDeviceRequest* request,
                            ambulo::v1::CreateDeviceResponse* response) override;

 private:
  Ingest* ingest_;
};

// The principal of a call from its `authorization` metadata (then the per-device rate limit).
motion::StatusOr<Principal> AuthenticateCall(Ingest& ingest, const grpc::ServerContext& context);

}  // namespace ambulo::gateway
