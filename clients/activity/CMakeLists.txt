# CLI commands for activity classification: import dsads, train activity, classify, eval activity.
add_library(ambulo_cli_activity
  commands.cc
  dsads_reader.cc
)
target_include_directories(ambulo_cli_activity PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ambulo_cli_activity
  PUBLIC ambulo_motion CLI11::CLI11 nlohmann_json::nlohmann_json
  PRIVATE ambulo_format ambulo_proto ambulo_activity_codec PkgConfig::LZMA)
ambulo_target_warnings(ambulo_cli_activity)
