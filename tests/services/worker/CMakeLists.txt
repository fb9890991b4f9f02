# The pipeline worker (issue 7 point 1) against a real throwaway PostgreSQL; the kill test runs
# the real ambulo-worker binary.
add_executable(worker_test worker_test.cc)
target_link_libraries(worker_test PRIVATE ambulo_worker_lib ambulo_cli_lib GTest::gtest_main
                      nlohmann_json::nlohmann_json)
target_compile_definitions(worker_test PRIVATE AMBULO_BIN_DIR="$<TARGET_FILE_DIR:ambulo-worker>")
add_dependencies(worker_test ambulo-worker)
ambulo_target_warnings(worker_test)
gtest_discover_tests(worker_test PROPERTIES LABELS "postgres" TIMEOUT 120)
