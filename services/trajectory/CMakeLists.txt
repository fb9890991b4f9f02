# ambulo-trajectory: TrajectoryService (ZUPT dead reckoning and hand-tracker fusion) over gRPC.
add_library(ambulo_trajectory_service
  trajectory_service.cc
)
target_include_directories(ambulo_trajectory_service PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ambulo_trajectory_service
  PUBLIC ambulo_runtime ambulo_motion ambulo_proto gRPC::grpc++
  PRIVATE ambulo_format nlohmann_json::nlohmann_json)
ambulo_target_warnings(ambulo_trajectory_service)

add_executable(ambulo-trajectory main.cc)
target_link_libraries(ambulo-trajectory PRIVATE ambulo_trajectory_service)
ambulo_target_warnings(ambulo-trajectory)
