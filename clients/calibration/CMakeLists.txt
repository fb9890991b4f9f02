# CLI commands for virtual IMUs and calibration: virtual-imu, calibrate, rectify, eval ...
add_library(ambulo_cli_calibration
  commands.cc
  data_io.cc
  eval.cc
)
target_include_directories(ambulo_cli_calibration PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ambulo_cli_calibration
  PUBLIC ambulo_motion CLI11::CLI11
  PRIVATE ambulo_format nlohmann_json::nlohmann_json PkgConfig::LZMA)
ambulo_target_warnings(ambulo_cli_calibration)

# The same commands as a standalone binary (evaluation runs without the full CLI).
add_executable(ambulo-calibration-cli main.cc)
target_link_libraries(ambulo-calibration-cli PRIVATE ambulo_cli_calibration)
ambulo_target_warnings(ambulo-calibration-cli)
