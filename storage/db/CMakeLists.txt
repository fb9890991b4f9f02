add_library(ambulo_db
  pg_cluster.cc
)
target_include_directories(ambulo_db PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ambulo_db PUBLIC ambulo_motion PostgreSQL::PostgreSQL)
ambulo_target_warnings(ambulo_db)
