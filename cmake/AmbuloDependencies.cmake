# Every dependency comes from Debian 12 packages (see README for the apt list).
find_package(Threads REQUIRED)

# Protobuf 3.21: Debian ships no ProtobufConfig.cmake, so the FindProtobuf module is used.
find_package(Protobuf REQUIRED)
# gRPC 1.51 ships a CMake config but no grpc_cpp_plugin target.
find_package(gRPC CONFIG REQUIRED)
find_program(GRPC_CPP_PLUGIN grpc_cpp_plugin REQUIRED)

find_package(Eigen3 3.4 CONFIG REQUIRED)

# OpenCV 4.6: the CMake config only comes with the large libopencv-dev meta package, so with the
# core + ml packages alone we locate headers and libraries directly.
find_package(OpenCV 4 QUIET COMPONENTS core ml)
if(OpenCV_FOUND)
  add_library(ambulo_opencv INTERFACE)
  target_include_directories(ambulo_opencv SYSTEM INTERFACE ${OpenCV_INCLUDE_DIRS})
  target_link_libraries(ambulo_opencv INTERFACE ${OpenCV_LIBS})
else()
  find_path(OPENCV_INCLUDE_DIR opencv2/core.hpp PATH_SUFFIXES opencv4 REQUIRED)
  find_library(OPENCV_CORE_LIBRARY opencv_core REQUIRED)
  find_library(OPENCV_ML_LIBRARY opencv_ml REQUIRED)
  add_library(ambulo_opencv INTERFACE)
  target_include_directories(ambulo_opencv SYSTEM INTERFACE ${OPENCV_INCLUDE_DIR})
  target_link_libraries(ambulo_opencv INTERFACE ${OPENCV_ML_LIBRARY} ${OPENCV_CORE_LIBRARY})
endif()

find_package(PostgreSQL REQUIRED)          # PostgreSQL::PostgreSQL (libpq 15)
find_package(GTest CONFIG REQUIRED)        # GTest::gtest, GTest::gtest_main, GTest::gmock
find_package(prometheus-cpp CONFIG REQUIRED)  # prometheus-cpp::core, prometheus-cpp::pull
find_package(CLI11 CONFIG REQUIRED)        # CLI11::CLI11
find_package(nlohmann_json 3 CONFIG REQUIRED)  # nlohmann_json::nlohmann_json
find_package(OpenSSL REQUIRED)             # OpenSSL::Crypto (SHA-256, random tokens)
find_package(PkgConfig REQUIRED)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
pkg_check_modules(LZMA REQUIRED IMPORTED_TARGET liblzma)
# cpp-httplib 0.11 in Debian is a compiled library without a CMake config.
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
find_package(benchmark CONFIG QUIET)
