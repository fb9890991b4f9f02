add_subdirectory(activity)
add_subdirectory(context)
add_subdirectory(trajectory)
add_subdirectory(calibration)
