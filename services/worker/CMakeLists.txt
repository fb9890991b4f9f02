# The pipeline worker (issue 7 point 1): ambulo_worker_lib + the ambulo-worker binary.
add_library(ambulo_worker_lib
  pipeline.cc
  worker.cc
)
target_include_directories(ambulo_worker_lib PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ambulo_worker_lib
  PUBLIC ambulo_runtime ambulo_db ambulo_format ambulo_motion ambulo_proto gRPC::grpc++
         prometheus-cpp::pull
  PRIVATE nlohmann_json::nlohmann_json)
ambulo_target_warnings(ambulo_worker_lib)

add_executable(ambulo-worker main.cc)
target_link_libraries(ambulo-worker PRIVATE ambulo_worker_lib CLI11::CLI11)
ambulo_target_warnings(ambulo-worker)
