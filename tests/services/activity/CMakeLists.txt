# ActivityService against a real in-process gRPC server, compared with motion/activity and the CLI.
add_executable(activity_service_test activity_service_test.cc)
target_link_libraries(activity_service_test PRIVATE
  ambulo_activity_service ambulo_activity_codec ambulo_cli_activity ambulo_format
  GTest::gtest_main nlohmann_json::nlohmann_json)
ambulo_target_warnings(activity_service_test)
gtest_discover_tests(activity_service_test DISCOVERY_TIMEOUT 30)
