add_executable(runtime_test runtime_test.cc)
target_link_libraries(runtime_test PRIVATE ambulo_runtime GTest::gtest_main nlohmann_json::nlohmann_json PkgConfig::HTTPLIB)
ambulo_target_warnings(runtime_test)
target_compile_definitions(runtime_test PRIVATE AMBULO_BIN_DIR="$<TARGET_FILE_DIR:ambulo-context>")
add_dependencies(runtime_test ambulo-context ambulo-activity ambulo-calibration ambulo-trajectory)
gtest_discover_tests(runtime_test)

# One folder per service: tests that run the real server.
foreach(service_area context activity calibration trajectory worker)
  if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/${service_area}/CMakeLists.txt")
    add_subdirectory(${service_area})
  endif()
endforeach()
