# The clinician dashboard: TypeScript + Chart.js, bundled with esbuild at build time into
# ${CMAKE_BINARY_DIR}/web (index.html + assets/), which the gateway serves at `/`.
#
# The npm project is staged in the build tree (sources copied next to node_modules), so the
# source tree never gets a node_modules folder. `npm ci` runs only when package-lock.json changes;
# the bundle is rebuilt when a source changes. Needs Node.js >= 18 (20 for the browser test) with npm, and the npm registry
# the first time (afterwards npm's cache).
find_program(AMBULO_NODE node)
find_program(AMBULO_NPM npm)
if(NOT AMBULO_NODE OR NOT AMBULO_NPM)
  message(FATAL_ERROR "The dashboard (gateway/web) needs Node.js >= 20 and npm on PATH: "
                      "run deploy/install-deps.sh (Debian packages nodejs npm)")
endif()
execute_process(COMMAND ${AMBULO_NODE} --version OUTPUT_VARIABLE ambulo_node_version
                OUTPUT_STRIP_TRAILING_WHITESPACE)
string(REGEX REPLACE "^v" "" ambulo_node_version "${ambulo_node_version}")
if(ambulo_node_version VERSION_LESS "18")
  message(FATAL_ERROR "The dashboard needs Node.js >= 18; ${AMBULO_NODE} is ${ambulo_node_version}")
elseif(ambulo_node_version VERSION_LESS "20")
  message(WARNING "Node.js ${ambulo_node_version} builds the dashboard, but its browser test "
                  "(playwright-core) needs Node.js >= 20")
endif()

set(dashboard_sources
  src/api.ts
  src/app.ts
  src/charts.ts
  src/dom.ts
  src/routes.ts
  src/time.ts
  src/types.ts
  src/views.ts
  src/index.html
  src/styles.css
)
set(dashboard_stage ${CMAKE_CURRENT_BINARY_DIR}/npm)
set(dashboard_out ${CMAKE_BINARY_DIR}/web)
file(MAKE_DIRECTORY ${dashboard_stage})  # the working directory of the commands below

# node_modules of the staged npm project (chart.js, esbuild, typescript, playwright-core for the
# browser test in tests/dashboard).
set_property(GLOBAL PROPERTY AMBULO_DASHBOARD_NODE_MODULES ${dashboard_stage}/node_modules)

add_custom_command(
  OUTPUT ${dashboard_stage}/npm-ci.stamp
  COMMAND ${CMAKE_COMMAND} -E copy_if_different
          ${CMAKE_CURRENT_SOURCE_DIR}/package.json ${CMAKE_CURRENT_SOURCE_DIR}/package-lock.json
          ${dashboard_stage}
  # --ignore-scripts: no install script is needed (esbuild's binary comes in @esbuild/<platform>).
  COMMAND ${AMBULO_NPM} ci --ignore-scripts --no-audit --no-fund --loglevel=error
  COMMAND ${CMAKE_COMMAND} -E touch ${dashboard_stage}/npm-ci.stamp
  WORKING_DIRECTORY ${dashboard_stage}
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/package.json ${CMAKE_CURRENT_SOURCE_DIR}/package-lock.json
  COMMENT "dashboard: npm ci"
  VERBATIM)

set(dashboard_staged)
foreach(f IN LISTS dashboard_sources ITEMS tsconfig.json build.mjs)
  add_custom_command(
    OUTPUT ${dashboard_stage}/${f}
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${CMAKE_CURRENT_SOURCE_DIR}/${f} ${dashboard_stage}/${f}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${f}
    VERBATIM)
  list(APPEND dashboard_staged ${dashboard_stage}/${f})
endforeach()

add_custom_command(
  OUTPUT ${dashboard_out}/index.html ${dashboard_out}/assets/app.js ${dashboard_out}/assets/app.css
  COMMAND ${AMBULO_NODE} ${dashboard_stage}/build.mjs --out ${dashboard_out}
  WORKING_DIRECTORY ${dashboard_stage}
  DEPENDS ${dashboard_stage}/npm-ci.stamp ${dashboard_staged}
  COMMENT "dashboard: type-check and bundle into ${dashboard_out}"
  VERBATIM)

add_custom_target(ambulo_dashboard ALL
  DEPENDS ${dashboard_out}/index.html ${dashboard_out}/assets/app.js ${dashboard_out}/assets/app.css)
