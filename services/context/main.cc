#include <memory>

#include "services/context/context_service.h"
#include "services/common/service_main.h"

int main(int argc, char** argv) {
  return ambulo::services::RunServiceMain(
      argc, argv,
      {.binary = "ambulo-context",
       .health_name = "ambulo.v1.ContextService",
       .default_port = 50061,
       .default_metrics_port = 9461,
       .make_service = [] { return std::make_unique<ambulo::services::context::ContextServiceImpl>(); }});
}
