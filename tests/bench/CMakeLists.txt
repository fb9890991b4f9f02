# Benchmarks: their own targets, not tests. Each prints ratios against a baseline measured in the
# same run; see docs/benchmarks.md.
add_executable(ingest_bench ingest_bench.cc)
target_link_libraries(ingest_bench PRIVATE ambulo_gateway_lib ambulo_db ambulo_format ambulo_motion CLI11::CLI11)
ambulo_target_warnings(ingest_bench)
