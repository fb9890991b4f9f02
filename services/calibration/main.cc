#include <memory>

#include "services/calibration/calibration_service.h"
#include "services/common/service_main.h"

int main(int argc, char** argv) {
  return ambulo::services::RunServiceMain(
      argc, argv,
      {.binary = "ambulo-calibration",
       .health_name = "ambulo.v1.CalibrationService",
       .default_port = 50063,
       .default_metrics_port = 9463,
       .make_service = [] { return std::make_unique<ambulo::services::calibration::CalibrationServiceImpl>(); }});
}
