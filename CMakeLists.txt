cmake_minimum_required(VERSION 3.25)
project(ambulo VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
include(AmbuloDependencies)
include(AmbuloWarnings)

enable_testing()

add_subdirectory(proto)
add_subdirectory(motion)
add_subdirectory(storage)
add_subdirectory(services)
add_subdirectory(gateway)
add_subdirectory(clients)
add_subdirectory(tests)
