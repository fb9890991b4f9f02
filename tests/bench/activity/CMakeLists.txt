# Activity benchmark: feature extraction + classification for a patient-day (issue 3 point 10).
# tests/bench/activity/run.py runs it next to the NumPy/scikit-learn pipeline and prints the ratio.
add_executable(activity_bench activity_bench.cc)
target_link_libraries(activity_bench PRIVATE ambulo_motion CLI11::CLI11)
ambulo_target_warnings(activity_bench)
