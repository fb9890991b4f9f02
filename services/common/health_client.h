// Client side of grpc.health.v1, for `ambulo up`, tests and container health checks.
#pragma once

#include <chrono>
#include <string>

#include "motion/core/status.h"

namespace ambulo::services {

// One Check call: OK when `service` ("" = the whole server) reports SERVING.
motion::Status CheckHealth(const std::string& address, const std::string& service = "",
                           std::chrono::milliseconds timeout = std::chrono::milliseconds(1000));

// Polls CheckHealth until SERVING or `timeout` elapses.
motion::Status WaitHealthy(const std::string& address, const std::string& service,
                           std::chrono::milliseconds timeout);

}  // namespace ambulo::services
