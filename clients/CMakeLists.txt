# Command libraries of each area (ambulo_cli_<area>), each adding subcommands to `ambulo`.
set(AMBULO_CLI_AREAS activity context trajectory calibration pipeline query)
foreach(area IN LISTS AMBULO_CLI_AREAS)
  add_subdirectory(${area})
endforeach()

# The `ambulo` CLI: all logic in ambulo_cli_lib, main.cc only wires.
add_library(ambulo_cli_lib
  chunking.cc
  cli.cc
  gateway_client.cc
  process.cc
  simulate.cc
  stack.cc
  upload.cc
)
target_include_directories(ambulo_cli_lib PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ambulo_cli_lib
  PUBLIC ambulo_motion ambulo_proto ambulo_format ambulo_db ambulo_runtime CLI11::CLI11
         gRPC::grpc++
  PRIVATE nlohmann_json::nlohmann_json OpenSSL::Crypto)
foreach(area IN LISTS AMBULO_CLI_AREAS)
  target_link_libraries(ambulo_cli_lib PUBLIC ambulo_cli_${area})
endforeach()
ambulo_target_warnings(ambulo_cli_lib)

add_executable(ambulo main.cc)
target_link_libraries(ambulo PRIVATE ambulo_cli_lib)
ambulo_target_warnings(ambulo)
