# Runtime shared by every binary: logs, config, metrics, gRPC bootstrap, status conversion.
add_library(ambulo_runtime
  log.cc
  config.cc
  status_convert.cc
  metrics.cc
  server.cc
  service_main.cc
  health_client.cc
)
target_include_directories(ambulo_runtime PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ambulo_runtime
  PUBLIC ambulo_motion ambulo_proto gRPC::grpc++ CLI11::CLI11 prometheus-cpp::pull Threads::Threads
  PRIVATE gRPC::grpc++_reflection)
ambulo_target_warnings(ambulo_runtime)

# Container health check: a small binary so that images need not ship the CLI for it.
add_executable(ambulo-health-probe health_probe_main.cc)
target_link_libraries(ambulo-health-probe PRIVATE ambulo_runtime CLI11::CLI11)
ambulo_target_warnings(ambulo-health-probe)
