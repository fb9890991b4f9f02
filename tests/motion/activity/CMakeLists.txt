# Activity classification tests and the development driver of the activity commands.
add_executable(ambulo-activity-tool activity_tool_main.cc)
target_link_libraries(ambulo-activity-tool PRIVATE ambulo_cli_activity)
ambulo_target_warnings(ambulo-activity-tool)

add_executable(activity_test features_test.cc classifier_test.cc)
target_link_libraries(activity_test PRIVATE ambulo_motion GTest::gtest_main)
ambulo_target_warnings(activity_test)
gtest_discover_tests(activity_test DISCOVERY_TIMEOUT 60)
