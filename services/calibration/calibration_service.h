// ambulo.v1.CalibrationService: a stateless translator between the v1 API and motion/.
#pragma once

#include "ambulo/v1/calibration.grpc.pb.h"

namespace ambulo::services::calibration {

class CalibrationServiceImpl final : public ambulo::v1::CalibrationService::Service {
 public:
  CalibrationServiceImpl() = default;
};

}  // namespace ambulo::services::calibration
