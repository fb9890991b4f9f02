include(GoogleTest)
# Test tree: one executable per area, discovered by ctest.
add_subdirectory(storage)
