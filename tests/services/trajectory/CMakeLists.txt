# TrajectoryService against a real in-process gRPC server and the real ambulo-trajectory binary,
# compared with the CLI's numbers.
add_executable(trajectory_service_test trajectory_service_test.cc)
target_link_libraries(trajectory_service_test PRIVATE
  ambulo_trajectory_service ambulo_cli_trajectory ambulo_format GTest::gtest_main
  nlohmann_json::nlohmann_json)
ambulo_target_warnings(trajectory_service_test)
target_compile_definitions(trajectory_service_test PRIVATE
  AMBULO_BIN_DIR="$<TARGET_FILE_DIR:ambulo-trajectory>")
add_dependencies(trajectory_service_test ambulo-trajectory)
gtest_discover_tests(trajectory_service_test DISCOVERY_TIMEOUT 60)
