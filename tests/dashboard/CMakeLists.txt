# End-to-end browser test of the dashboard: the real stack (`ambulo up`), the CLI, and Debian's
# chromium driven by playwright-core (pinned in gateway/web/package-lock.json, installed by the
# ambulo_dashboard target). Label `browser` (it also starts PostgreSQL: `postgres`).
# Screenshots and the page report go to ${CMAKE_CURRENT_BINARY_DIR}/output.
find_program(AMBULO_CHROMIUM NAMES chromium chromium-browser)
if(NOT AMBULO_CHROMIUM)
  set(AMBULO_CHROMIUM "")  # the test fails with "chromium was not found"
endif()
get_property(dashboard_node_modules GLOBAL PROPERTY AMBULO_DASHBOARD_NODE_MODULES)
find_program(AMBULO_NODE node)

add_executable(dashboard_browser_test browser_test.cc)
target_include_directories(dashboard_browser_test PRIVATE ${PROJECT_SOURCE_DIR})  # tests/cli/subprocess.h
target_link_libraries(dashboard_browser_test PRIVATE
  PkgConfig::HTTPLIB nlohmann_json::nlohmann_json GTest::gtest_main Threads::Threads)
target_compile_definitions(dashboard_browser_test PRIVATE
  AMBULO_BIN_DIR="$<TARGET_FILE_DIR:ambulo>"
  AMBULO_WEB_DIR="${CMAKE_BINARY_DIR}/web"
  AMBULO_NODE_MODULES="${dashboard_node_modules}"
  AMBULO_NODE="${AMBULO_NODE}"
  AMBULO_CHROMIUM="${AMBULO_CHROMIUM}"
  AMBULO_DASHBOARD_DRIVER="${CMAKE_CURRENT_SOURCE_DIR}/drive.mjs"
  AMBULO_DASHBOARD_OUT="${CMAKE_CURRENT_BINARY_DIR}/output")
foreach(dep ambulo ambulo-gateway ambulo-worker ambulo-context ambulo-activity ambulo-calibration
            ambulo-trajectory ambulo_dashboard)
  if(TARGET ${dep})
    add_dependencies(dashboard_browser_test ${dep})
  endif()
endforeach()
ambulo_target_warnings(dashboard_browser_test)
gtest_discover_tests(dashboard_browser_test PROPERTIES LABELS "browser;postgres" TIMEOUT 600)

# Unit tests of the page's pure modules (zone calendar math, routes) with node's test runner.
add_test(NAME dashboard_unit
         COMMAND ${AMBULO_NODE} --test ${CMAKE_CURRENT_SOURCE_DIR}/unit_test.mjs
         WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
set_tests_properties(dashboard_unit PROPERTIES
  LABELS "dashboard" TIMEOUT 60 ENVIRONMENT "AMBULO_NODE_MODULES=${dashboard_node_modules}")
