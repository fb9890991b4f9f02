# Activity classification tests and the development driver of the activity commands.
add_executable(ambulo-activity-tool activity_tool_main.cc)
target_link_libraries(ambulo-activity-tool PRIVATE ambulo_cli_activity)
ambulo_target_warnings(ambulo-activity-tool)
