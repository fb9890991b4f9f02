# Tests of the `ambulo` CLI and the synthetic-session generator (motion/sim).
add_executable(cli_simulator_test simulator_test.cc)
target_link_libraries(cli_simulator_test PRIVATE ambulo_cli_lib GTest::gtest_main)
ambulo_target_warnings(cli_simulator_test)
gtest_discover_tests(cli_simulator_test)

add_executable(cli_chunking_test chunking_test.cc)
target_link_libraries(cli_chunking_test PRIVATE ambulo_cli_lib GTest::gtest_main)
ambulo_target_warnings(cli_chunking_test)
gtest_discover_tests(cli_chunking_test)

# Black-box: the real `ambulo` and `ambulo-gateway` binaries over a throwaway PostgreSQL. The
# gateway is expected next to `ambulo`; the test fails (not skips) when it is missing.
add_executable(cli_e2e_test e2e_test.cc)
target_link_libraries(cli_e2e_test PRIVATE ambulo_cli_lib GTest::gtest_main)
target_compile_definitions(cli_e2e_test PRIVATE AMBULO_BIN_DIR="$<TARGET_FILE_DIR:ambulo>")
add_dependencies(cli_e2e_test ambulo)
if(TARGET ambulo-gateway)
  add_dependencies(cli_e2e_test ambulo-gateway)
endif()
ambulo_target_warnings(cli_e2e_test)
gtest_discover_tests(cli_e2e_test PROPERTIES LABELS "postgres" TIMEOUT 180)
