// Thin synchronous client of the gateway's gRPC API (ambulo.v1.IngestService, AdminService).
//
// Every call authenticates with `authorization: Bearer <token>` metadata: a device token for
// uploads and status, the admin token (written by the gateway to --admin-token-file) for
// CreateDevice, status and ExportSession of any session. Errors come back as motion::Status with
// the gRPC code and the server's message.
#pragma once

#include <chrono>
#include <memory>
#include <string>

#include <grpcpp/grpcpp.h>

#include "ambulo/v1/ingest.grpc.pb.h"
#include "motion/core/session.h"
#include "motion/core/status.h"

namespace ambulo::cli {

// A channel to `address` ("host:port") that reconnects quickly after the server restarts
// (reconnect backoff 100 ms .. 2 s instead of gRPC's 1 s .. 120 s).
std::shared_ptr<grpc::Channel> MakeChannel(const std::string& address);

// Adds the bearer token (if non-empty) and a deadline `timeout` from now.
void PrepareContext(grpc::ClientContext& context, const std::string& token,
                    std::chrono::milliseconds timeout);

motion::Status FromGrpc(const grpc::Status& status);

// UNAVAILABLE, DEADLINE_EXCEEDED and RESOURCE_EXHAUSTED: worth retrying after a pause.
bool IsRetryable(motion::StatusCode code);

motion::StatusOr<ambulo::v1::CreateDeviceResponse> CreateDevice(
    const std::string& address, const std::string& admin_token,
    const ambulo::v1::CreateDeviceRequest& request);

motion::StatusOr<ambulo::v1::UploadStatus> GetUploadStatus(
    ambulo::v1::IngestService::StubInterface& stub, const std::string& token,
    const std::string& session_id, std::chrono::milliseconds timeout = std::chrono::seconds(30));

// Reads a stored session back: the metadata, then the decoded chunks, concatenated per stream
// in time order. The result passes motion::ValidateSession (checked).
motion::StatusOr<motion::Session> ExportSession(const std::string& address,
                                                const std::string& token,
                                                const std::string& session_id);

}  // namespace ambulo::cli
