# CLI commands for context: importers, train/eval context, eval energy (ambulo_cli_context).
find_package(ZLIB REQUIRED)
add_library(ambulo_cli_context
  commands.cc
  dataset.cc
  evaluate.cc
  importers.cc
)
target_include_directories(ambulo_cli_context PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ambulo_cli_context
  PUBLIC ambulo_motion ambulo_format ambulo_proto CLI11::CLI11 nlohmann_json::nlohmann_json
  PRIVATE ZLIB::ZLIB PkgConfig::LZMA OpenSSL::Crypto)
ambulo_target_warnings(ambulo_cli_context)
