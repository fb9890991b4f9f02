# ActivityService: the model codec (shared with the CLI), the logic library (tests and
# benchmarks link it) and the ambulo-activity binary.
add_library(ambulo_activity_codec
  model_codec.cc
)
target_include_directories(ambulo_activity_codec PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ambulo_activity_codec
  PUBLIC ambulo_motion ambulo_proto nlohmann_json::nlohmann_json
  PRIVATE OpenSSL::Crypto)
ambulo_target_warnings(ambulo_activity_codec)

add_library(ambulo_activity_service
  activity_service.cc
)
target_include_directories(ambulo_activity_service PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ambulo_activity_service
  PUBLIC ambulo_runtime ambulo_motion ambulo_proto ambulo_activity_codec
  PRIVATE ambulo_format nlohmann_json::nlohmann_json)
ambulo_target_warnings(ambulo_activity_service)

add_executable(ambulo-activity main.cc)
target_link_libraries(ambulo-activity PRIVATE ambulo_activity_service)
ambulo_target_warnings(ambulo-activity)
