#include <memory>

#include "services/activity/activity_service.h"
#include "services/common/service_main.h"

int main(int argc, char** argv) {
  return ambulo::services::RunServiceMain(
      argc, argv,
      {.binary = "ambulo-activity",
       .health_name = "ambulo.v1.ActivityService",
       .default_port = 50062,
       .default_metrics_port = 9462,
       .make_service = [] { return std::make_unique<ambulo::services::activity::ActivityServiceImpl>(); }});
}
