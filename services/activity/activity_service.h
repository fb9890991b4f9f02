// ambulo.v1.ActivityService: a stateless translator between the v1 API and motion/.
#pragma once

#include "ambulo/v1/activity.grpc.pb.h"

namespace ambulo::services::activity {

class ActivityServiceImpl final : public ambulo::v1::ActivityService::Service {
 public:
  ActivityServiceImpl() = default;
};

}  // namespace ambulo::services::activity
