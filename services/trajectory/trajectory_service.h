// ambulo.v1.TrajectoryService: a stateless translator between the v1 API and motion/.
#pragma once

#include "ambulo/v1/trajectory.grpc.pb.h"

namespace ambulo::services::trajectory {

class TrajectoryServiceImpl final : public ambulo::v1::TrajectoryService::Service {
 public:
  TrajectoryServiceImpl() = default;
};

}  // namespace ambulo::services::trajectory
