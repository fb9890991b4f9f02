# The one versioned API: every binary and client links ambulo_proto.
set(AMBULO_PROTOS
  ambulo/v1/common.proto
  ambulo/v1/session.proto
  ambulo/v1/ingest.proto
  ambulo/v1/context.proto
  ambulo/v1/activity.proto
  ambulo/v1/calibration.proto
  ambulo/v1/trajectory.proto
  ambulo/v1/query.proto
  grpc/health/v1/health.proto
)
add_library(ambulo_proto ${AMBULO_PROTOS})
target_link_libraries(ambulo_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)
target_include_directories(ambulo_proto SYSTEM PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
protobuf_generate(TARGET ambulo_proto LANGUAGE cpp
  IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
  PROTOC_OUT_DIR ${CMAKE_CURRENT_BINARY_DIR})
protobuf_generate(TARGET ambulo_proto LANGUAGE grpc
  GENERATE_EXTENSIONS .grpc.pb.h .grpc.pb.cc
  PLUGIN "protoc-gen-grpc=${GRPC_CPP_PLUGIN}"
  IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
  PROTOC_OUT_DIR ${CMAKE_CURRENT_BINARY_DIR})
