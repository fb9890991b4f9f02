# TrajectoryService against a real in-process gRPC server, compared with the CLI's numbers.
add_executable(trajectory_service_test trajectory_service_test.cc)
target_link_libraries(trajectory_service_test PRIVATE
  ambulo_trajectory_service ambulo_cli_trajectory ambulo_format GTest::gtest_main
  nlohmann_json::nlohmann_json)
ambulo_target_warnings(trajectory_service_test)
gtest_discover_tests(trajectory_service_test DISCOVERY_TIMEOUT 60)
