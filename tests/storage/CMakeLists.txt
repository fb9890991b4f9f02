add_executable(pg_cluster_test pg_cluster_test.cc)
target_link_libraries(pg_cluster_test PRIVATE ambulo_db GTest::gtest_main)
ambulo_target_warnings(pg_cluster_test)
gtest_discover_tests(pg_cluster_test PROPERTIES LABELS "postgres")
