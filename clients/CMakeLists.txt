add_subdirectory(activity)
add_subdirectory(context)
