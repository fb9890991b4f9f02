# Latency from the last chunk of a session to its results being queryable (issue 7 point 7).
add_executable(pipeline_bench pipeline_bench.cc)
target_link_libraries(pipeline_bench PRIVATE ambulo_worker_lib ambulo_cli_lib CLI11::CLI11
                      nlohmann_json::nlohmann_json)
target_compile_definitions(pipeline_bench PRIVATE AMBULO_BIN_DIR="$<TARGET_FILE_DIR:ambulo-worker>")
ambulo_target_warnings(pipeline_bench)
