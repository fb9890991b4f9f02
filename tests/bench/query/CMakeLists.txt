# query_bench: the query API with 1,000 simulated patients x 30 days of results (issue 7, point 7).
add_executable(query_bench query_bench.cc)
target_link_libraries(query_bench PRIVATE
  ambulo_gateway_lib ambulo_db ambulo_proto ambulo_runtime PkgConfig::HTTPLIB CLI11::CLI11)
ambulo_target_warnings(query_bench)
