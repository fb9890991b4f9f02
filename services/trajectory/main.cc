#include <memory>

#include "services/trajectory/trajectory_service.h"
#include "services/common/service_main.h"

int main(int argc, char** argv) {
  return ambulo::services::RunServiceMain(
      argc, argv,
      {.binary = "ambulo-trajectory",
       .health_name = "ambulo.v1.TrajectoryService",
       .default_port = 50064,
       .default_metrics_port = 9464,
       .make_service = [] { return std::make_unique<ambulo::services::trajectory::TrajectoryServiceImpl>(); }});
}
