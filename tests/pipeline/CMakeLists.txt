# End to end: real PostgreSQL + the four real service binaries + the worker (issue 7 point 1).
add_executable(pipeline_e2e_test pipeline_e2e_test.cc)
target_link_libraries(pipeline_e2e_test PRIVATE ambulo_worker_lib ambulo_cli_lib GTest::gtest_main
                      nlohmann_json::nlohmann_json)
target_compile_definitions(pipeline_e2e_test PRIVATE AMBULO_BIN_DIR="$<TARGET_FILE_DIR:ambulo-worker>")
add_dependencies(pipeline_e2e_test ambulo-worker ambulo-context ambulo-activity ambulo-calibration
                 ambulo-trajectory)
ambulo_target_warnings(pipeline_e2e_test)
gtest_discover_tests(pipeline_e2e_test PROPERTIES LABELS "postgres" TIMEOUT 240)
