# CLI commands of the read side: user/study/audit administration (directly on the database) and
# `ambulo query ...` through the gateway (gRPC, or HTTP JSON with --http).
add_library(ambulo_cli_query
  commands.cc
  query_client.cc
)
target_include_directories(ambulo_cli_query PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ambulo_cli_query
  PUBLIC ambulo_motion ambulo_proto CLI11::CLI11 gRPC::grpc++
  PRIVATE ambulo_db nlohmann_json::nlohmann_json PkgConfig::HTTPLIB protobuf::libprotobuf)
ambulo_target_warnings(ambulo_cli_query)
