# Integration tests of storage/db against a real throwaway PostgreSQL (one cluster per test
# process, see db_env.h), and the ingest benchmark (not a test).
add_executable(db_test
  db_env.cc
  migrate_test.cc
  auth_test.cc
  ingest_test.cc
  jobs_test.cc
  copy_pool_test.cc
  models_audit_test.cc
)
target_link_libraries(db_test PRIVATE ambulo_db GTest::gtest_main Threads::Threads)
ambulo_target_warnings(db_test)
gtest_discover_tests(db_test PROPERTIES LABELS "postgres" DISCOVERY_TIMEOUT 30)

add_executable(db_ingest_bench db_ingest_bench.cc)
target_link_libraries(db_ingest_bench PRIVATE ambulo_db CLI11::CLI11 Threads::Threads)
ambulo_target_warnings(db_ingest_bench)
