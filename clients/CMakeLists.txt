# Command libraries of other areas (ambulo_cli_activity, _context, _trajectory, _calibration);
# added first so that the if(TARGET ...) checks below see them.
add_subdirectory(activity)
add_subdirectory(context)
add_subdirectory(trajectory)
add_subdirectory(calibration)
foreach(optional_area pipeline query)
  if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/${optional_area}/CMakeLists.txt")
    add_subdirectory(${optional_area})
  endif()
endforeach()

# The `ambulo` CLI: all logic in ambulo_cli_lib, main.cc only wires.
add_library(ambulo_cli_lib
  chunking.cc
  cli.cc
  gateway_client.cc
  process.cc
  simulate.cc
  stack.cc
  upload.cc
)
target_include_directories(ambulo_cli_lib PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ambulo_cli_lib
  PUBLIC ambulo_motion ambulo_proto ambulo_format ambulo_db ambulo_runtime CLI11::CLI11
         gRPC::grpc++
  PRIVATE nlohmann_json::nlohmann_json OpenSSL::Crypto)
if(TARGET ambulo_cli_activity)
  target_link_libraries(ambulo_cli_lib PUBLIC ambulo_cli_activity)
  target_compile_definitions(ambulo_cli_lib PRIVATE AMBULO_HAVE_CLI_ACTIVITY=1)
endif()
if(TARGET ambulo_cli_context)
  target_link_libraries(ambulo_cli_lib PUBLIC ambulo_cli_context)
  target_compile_definitions(ambulo_cli_lib PRIVATE AMBULO_HAVE_CLI_CONTEXT=1)
endif()
if(TARGET ambulo_cli_trajectory)
  target_link_libraries(ambulo_cli_lib PUBLIC ambulo_cli_trajectory)
  target_compile_definitions(ambulo_cli_lib PRIVATE AMBULO_HAVE_CLI_TRAJECTORY=1)
endif()
if(TARGET ambulo_cli_calibration)
  target_link_libraries(ambulo_cli_lib PUBLIC ambulo_cli_calibration)
  target_compile_definitions(ambulo_cli_lib PRIVATE AMBULO_HAVE_CLI_CALIBRATION=1)
endif()
if(TARGET ambulo_cli_pipeline)
  target_link_libraries(ambulo_cli_lib PUBLIC ambulo_cli_pipeline)
  target_compile_definitions(ambulo_cli_lib PRIVATE AMBULO_HAVE_CLI_PIPELINE=1)
endif()
if(TARGET ambulo_cli_query)
  target_link_libraries(ambulo_cli_lib PUBLIC ambulo_cli_query)
  target_compile_definitions(ambulo_cli_lib PRIVATE AMBULO_HAVE_CLI_QUERY=1)
endif()
ambulo_target_warnings(ambulo_cli_lib)

add_executable(ambulo main.cc)
target_link_libraries(ambulo PRIVATE ambulo_cli_lib)
ambulo_target_warnings(ambulo)
