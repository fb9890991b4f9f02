# Context classification tests: members, committee, schedules (pure), real data (via the CLI lib).
add_executable(context_test
  members_test.cc
  committee_test.cc
  schedule_test.cc
)
target_link_libraries(context_test PRIVATE ambulo_motion GTest::gtest_main)
ambulo_target_warnings(context_test)
gtest_discover_tests(context_test)
