# Benchmarks: their own targets, not tests. Each prints ratios against a baseline measured in the
# same run; see docs/benchmarks.md.
add_executable(ingest_bench ingest_bench.cc)
target_link_libraries(ingest_bench PRIVATE ambulo_gateway_lib ambulo_db ambulo_format ambulo_motion CLI11::CLI11)
ambulo_target_warnings(ingest_bench)

# Per-area benchmarks, each in its own folder.
foreach(bench_area activity context trajectory calibration query pipeline)
  if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/${bench_area}/CMakeLists.txt")
    add_subdirectory(${bench_area})
  endif()
endforeach()
