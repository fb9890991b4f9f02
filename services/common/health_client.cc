#include "services/common/health_client.h"

#include <thread>

#include <grpcpp/grpcpp.h>

#include "grpc/health/v1/health.grpc.pb.h"
#include "services/common/status_convert.h"

namespace ambulo::services {

motion::Status CheckHealth(const std::string& address, const std::string& service,
                           std::chrono::milliseconds timeout) {
  auto channel = grpc::CreateChannel(address, grpc::InsecureChannelCredentials());
  auto stub = grpc::health::v1::Health::NewStub(channel);
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + timeout);
  grpc::health::v1::HealthCheckRequest req;
  req.set_service(service);
  grpc::health::v1::HealthCheckResponse resp;
  const grpc::Status st = stub->Check(&ctx, req, &resp);
  if (!st.ok()) return FromGrpcStatus(st);
  if (resp.status() != grpc::health::v1::HealthCheckResponse::SERVING) {
    return {motion::StatusCode::kUnavailable,
            address + " " + service + ": not serving (status " + std::to_string(resp.status()) + ")"};
  }
  return motion::Status::Ok();
}

motion::Status WaitHealthy(const std::string& address, const std::string& service,
                           std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  motion::Status last;
  do {
    last = CheckHealth(address, service, std::chrono::milliseconds(500));
    if (last.ok()) return last;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  } while (std::chrono::steady_clock::now() < deadline);
  return last;
}

}  // namespace ambulo::services
