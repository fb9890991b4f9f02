# The pure algorithm library: Eigen publicly, OpenCV privately, nothing of I/O.
# Each area folder adds its sources with target_sources(ambulo_motion PRIVATE ...).
add_library(ambulo_motion
  core/status.cc
  core/session.cc
)
target_include_directories(ambulo_motion PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ambulo_motion PUBLIC Eigen3::Eigen PRIVATE ambulo_opencv)
ambulo_target_warnings(ambulo_motion)

add_subdirectory(activity)
add_subdirectory(context)
add_subdirectory(sim)
add_subdirectory(orientation)
add_subdirectory(trajectory)
add_subdirectory(signal)
add_subdirectory(mocap)
add_subdirectory(calibration)
if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/clinical/CMakeLists.txt")
  add_subdirectory(clinical)  # clinical rules over results (issue 7)
endif()
