# Dashboard tests run by node: unit tests (JS kinematics against the C++ CLI) and end-to-end
# tests in Debian's chromium against the real server. They need `./run setup` (npm ci in web/).
find_program(NODE node)
if(NOT NODE)
  message(STATUS "node not found: dashboard tests are not registered")
  return()
endif()
add_test(NAME web.unit COMMAND ${NODE} --test ${PROJECT_SOURCE_DIR}/web/tests/unit/
         WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}/web)
set_tests_properties(web.unit PROPERTIES TIMEOUT 300
  ENVIRONMENT "REBARCELL_BINARY_DIR=${PROJECT_BINARY_DIR}")
file(GLOB _e2e CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/web/tests/e2e/*.test.mjs)
if(_e2e)
  add_test(NAME web.e2e COMMAND ${NODE} --test --test-concurrency=1 ${_e2e}
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}/web)
  set_tests_properties(web.e2e PROPERTIES TIMEOUT 600 RUN_SERIAL TRUE
    ENVIRONMENT "REBARCELL_BINARY_DIR=${PROJECT_BINARY_DIR}")
endif()
