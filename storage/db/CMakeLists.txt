# Migrations: every migrations/NNNN_name.sql, applied in file-name order. Each file is embedded
# into the library as a raw string literal, so binaries need no files at run time; adding or
# editing a file re-runs CMake (CONFIGURE_DEPENDS / CMAKE_CONFIGURE_DEPENDS).
file(GLOB AMBULO_DB_MIGRATIONS RELATIVE "${CMAKE_CURRENT_SOURCE_DIR}" CONFIGURE_DEPENDS
  "${CMAKE_CURRENT_SOURCE_DIR}/migrations/[0-9][0-9][0-9][0-9]_*.sql")
list(SORT AMBULO_DB_MIGRATIONS)
set(AMBULO_DB_MIGRATION_ENTRIES "")
foreach(migration IN LISTS AMBULO_DB_MIGRATIONS)
  set(migration_path "${CMAKE_CURRENT_SOURCE_DIR}/${migration}")
  file(READ "${migration_path}" migration_sql)
  get_filename_component(migration_name "${migration}" NAME_WE)
  string(FIND "${migration_sql}" ")ambulo_sql\"" delimiter_pos)
  if(NOT delimiter_pos EQUAL -1)
    message(FATAL_ERROR "${migration} contains the raw-string delimiter )ambulo_sql\"")
  endif()
  string(APPEND AMBULO_DB_MIGRATION_ENTRIES
    "    Migration{\"${migration_name}\", R\"ambulo_sql(${migration_sql})ambulo_sql\"},\n")
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS "${migration_path}")
endforeach()
configure_file(migrations_embedded.cc.in "${CMAKE_CURRENT_BINARY_DIR}/migrations_embedded.cc"
  @ONLY)

add_library(ambulo_db
  pg_cluster.cc
  connection.cc
  copy.cc
  pool.cc
  migrate.cc
  auth.cc
  ingest.cc
  jobs.cc
  audit.cc
  models.cc
  results.cc
  query.cc
  "${CMAKE_CURRENT_BINARY_DIR}/migrations_embedded.cc"
)
target_include_directories(ambulo_db PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ambulo_db
  PUBLIC ambulo_motion PostgreSQL::PostgreSQL
  PRIVATE OpenSSL::Crypto
)
ambulo_target_warnings(ambulo_db)
