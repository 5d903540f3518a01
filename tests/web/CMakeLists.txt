# Dashboard tests run by node: unit tests (JS kinematics against the C++ CLI, playback on a plan
# the CLI makes; they start the server once for a cage placement) and end-to-end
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
# The browser flows (web/tests/e2e/): playwright-core from web/node_modules drives
# /usr/bin/chromium headless (swiftshader WebGL) against build/bin/rebarcell-server on 127.0.0.1
# (free port, temporary database). They need the server and the CLI built, and `./run setup`.
if(EXISTS /usr/bin/chromium AND EXISTS ${PROJECT_SOURCE_DIR}/web/node_modules/playwright-core)
  add_test(NAME web.e2e COMMAND ${NODE} --test --test-concurrency=1 ${PROJECT_SOURCE_DIR}/web/tests/e2e/
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}/web)
  # One browser and one server at a time: chromium is heavy on this 2-core machine. About 3 min
  # on an idle machine, most of it planning rc1 for real (plan.test.mjs); the timeout leaves room
  # for a loaded one.
  set_tests_properties(web.e2e PROPERTIES TIMEOUT 900 RESOURCE_LOCK chromium
    ENVIRONMENT "REBARCELL_BINARY_DIR=${PROJECT_BINARY_DIR}")
else()
  message(STATUS "chromium or web/node_modules/playwright-core missing (./run setup): web.e2e is not registered")
endif()
# The dashboard in Firefox (web/tests/firefox/): Debian's firefox-esr, headless, driven over
# WebDriver BiDi by a small client of its own (playwright-core cannot drive a stock Firefox:
# docs/dashboard.md, "Firefox"). A bounded smoke flow, about 20 s.
if(EXISTS /usr/bin/firefox-esr AND EXISTS ${PROJECT_SOURCE_DIR}/web/node_modules/playwright-core)
  add_test(NAME web.firefox COMMAND ${NODE} --test --test-concurrency=1 ${PROJECT_SOURCE_DIR}/web/tests/firefox/
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}/web)
  set_tests_properties(web.firefox PROPERTIES TIMEOUT 300 RESOURCE_LOCK chromium
    ENVIRONMENT "REBARCELL_BINARY_DIR=${PROJECT_BINARY_DIR}")
else()
  message(STATUS "firefox-esr or web/node_modules/playwright-core missing (./run setup): web.firefox is not registered")
endif()
