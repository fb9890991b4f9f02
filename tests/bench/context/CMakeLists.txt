# context_bench: classifications per second on one core, with baselines (not a test).
add_executable(context_bench context_bench.cc)
target_link_libraries(context_bench PRIVATE ambulo_context_service ambulo_cli_context ambulo_format CLI11::CLI11)
ambulo_target_warnings(context_bench)
