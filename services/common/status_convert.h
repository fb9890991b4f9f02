// The service boundary: motion::Status <-> grpc::Status and HTTP status codes.
#pragma once

#include <grpcpp/support/status.h>

#include "motion/core/status.h"

namespace ambulo::services {

grpc::Status ToGrpcStatus(const motion::Status& status);
motion::Status FromGrpcStatus(const grpc::Status& status);
// 400 INVALID_ARGUMENT/FAILED_PRECONDITION/OUT_OF_RANGE, 401, 403, 404, 409 ALREADY_EXISTS/ABORTED,
// 413 RESOURCE_EXHAUSTED when `too_large`, else 429, 500, 501, 503, 504.
int ToHttpStatus(motion::StatusCode code, bool too_large = false);

}  // namespace ambulo::services
