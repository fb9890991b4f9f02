# CLI commands for orientation and trajectory: import broad, orient, reconstruct, eval.
add_library(ambulo_cli_trajectory
  commands.cc
  datasets.cc
)
target_include_directories(ambulo_cli_trajectory PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ambulo_cli_trajectory
  PUBLIC ambulo_motion CLI11::CLI11 nlohmann_json::nlohmann_json
  PRIVATE ambulo_format PkgConfig::LZMA)
ambulo_target_warnings(ambulo_cli_trajectory)

# The same commands as a standalone binary (handy for evaluation runs).
add_executable(ambulo-trajectory-cli main.cc)
target_link_libraries(ambulo-trajectory-cli PRIVATE ambulo_cli_trajectory)
ambulo_target_warnings(ambulo-trajectory-cli)
