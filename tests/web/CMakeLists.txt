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
# The browser flows (web/tests/e2e/, `cd web && npm run test:e2e` after a build) are not yet
# registered here: they were written against the server but not yet run green end to end, and
# ctest only holds tests that pass (issue [WEB] notes say what is missing).
