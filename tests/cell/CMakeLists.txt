# tests/cell: the cell simulator (tools/rebarcell-cell) alone and end to end against the real
# rebarcell-server binary on 127.0.0.1 (child processes, temporary database).
file(GLOB cell_test_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc)
add_executable(test_cell ${cell_test_srcs})
find_package(Boost 1.74 REQUIRED COMPONENTS system)
find_package(nlohmann_json 3 REQUIRED)
target_link_libraries(test_cell PRIVATE rebarcell_cell_sim rebarcell_storage nlohmann_json::nlohmann_json Boost::system
  GTest::gtest GTest::gmock GTest::gtest_main)
target_compile_definitions(test_cell PRIVATE
  REBARCELL_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  REBARCELL_BINARY_DIR="${PROJECT_BINARY_DIR}"
  REBARCELL_SHARED_DIR_DEFAULT="${REBARCELL_SHARED_DIR}")
add_dependencies(test_cell rebarcell rebarcell-cell rebarcell-server)
# 1200 s: the rc1-jig end-to-end test plans 30 bars on the server first (about 100 s on two
# cores, more when ctest runs other tests beside it); a timeout guards against a hang only.
gtest_discover_tests(test_cell TEST_PREFIX "cell." DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 1200)
