# Orientation / trajectory / fusion throughput on one core, with ratios against plain strapdown
# integration measured in the same run (issue 6 point 6). Not a test: run it by hand.
add_executable(trajectory_bench trajectory_bench.cc)
target_link_libraries(trajectory_bench PRIVATE ambulo_motion)
ambulo_target_warnings(trajectory_bench)
