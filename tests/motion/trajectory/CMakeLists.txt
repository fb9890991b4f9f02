# Orientation and dead-reckoning tests (issue 6).
add_executable(trajectory_test
  dead_reckoning_test.cc
  hand_fusion_test.cc
  orientation_test.cc
)
target_link_libraries(trajectory_test PRIVATE ambulo_motion GTest::gtest_main)
ambulo_target_warnings(trajectory_test)
gtest_discover_tests(trajectory_test DISCOVERY_TIMEOUT 60)

# Real-data regression guards; skip when AMBULO_DATA is missing. They use the dataset readers of
# clients/trajectory, so they exist only when that library is built.
if(TARGET ambulo_cli_trajectory)
add_executable(trajectory_real_data_test real_data_test.cc)
target_link_libraries(trajectory_real_data_test PRIVATE ambulo_cli_trajectory GTest::gtest_main)
target_compile_definitions(trajectory_real_data_test PRIVATE AMBULO_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
ambulo_target_warnings(trajectory_real_data_test)
gtest_discover_tests(trajectory_real_data_test DISCOVERY_TIMEOUT 60)
endif()
