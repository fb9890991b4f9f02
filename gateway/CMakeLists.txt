# The gateway: ingest (gRPC + HTTP), auth, limits, admin, the query API and the dashboard's files. All logic in ambulo_gateway_lib;
# ambulo-gateway only parses flags and wires.
add_library(ambulo_gateway_lib
  validation.cc
  rate_limiter.cc
  gateway_metrics.cc
  ingest.cc
  grpc_services.cc
  http_api.cc
  query_auth.cc
  query_api.cc
  query_service.cc
  static_files.cc
  gateway.cc
)
target_include_directories(ambulo_gateway_lib PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ambulo_gateway_lib
  PUBLIC ambulo_runtime ambulo_db ambulo_format ambulo_proto ambulo_motion
  PRIVATE PkgConfig::HTTPLIB OpenSSL::Crypto Threads::Threads)
ambulo_target_warnings(ambulo_gateway_lib)

add_executable(ambulo-gateway main.cc)
target_link_libraries(ambulo-gateway PRIVATE ambulo_gateway_lib CLI11::CLI11)
ambulo_target_warnings(ambulo-gateway)

if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/web/CMakeLists.txt")
  add_subdirectory(web)  # the clinician dashboard, bundled at build time
endif()
