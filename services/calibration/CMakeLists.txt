# CalibrationService: logic library (tests link it) + the ambulo-calibration binary.
add_library(ambulo_calibration_service
  calibration_service.cc
)
target_include_directories(ambulo_calibration_service PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ambulo_calibration_service
  PUBLIC ambulo_runtime ambulo_motion ambulo_proto ambulo_format)
ambulo_target_warnings(ambulo_calibration_service)

add_executable(ambulo-calibration main.cc)
target_link_libraries(ambulo-calibration PRIVATE ambulo_calibration_service)
ambulo_target_warnings(ambulo-calibration)
