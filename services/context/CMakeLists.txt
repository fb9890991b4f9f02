# ContextService: logic library (tests and benchmarks link it) + the ambulo-context binary.
add_library(ambulo_context_service
  context_service.cc
  options.cc
)
target_include_directories(ambulo_context_service PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ambulo_context_service
  PUBLIC ambulo_runtime ambulo_motion ambulo_proto ambulo_format
  PRIVATE nlohmann_json::nlohmann_json)
ambulo_target_warnings(ambulo_context_service)

add_executable(ambulo-context main.cc)
target_link_libraries(ambulo-context PRIVATE ambulo_context_service)
ambulo_target_warnings(ambulo-context)
