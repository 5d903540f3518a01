find_package(nlohmann_json 3 REQUIRED)
# The command-line program. Each subcommand family lives in its own file (cmd_*.cc).
file(GLOB cli_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/rebarcell/*.cc)
add_executable(rebarcell ${cli_srcs})
target_link_libraries(rebarcell PRIVATE rebarcell_formats nlohmann_json::nlohmann_json)
target_compile_definitions(rebarcell PRIVATE REBARCELL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# The cell PC simulator: build/bin/rebarcell-cell (docs/cell-simulator.md). Its library (all but
# main.cc) is linked by the tests in tests/cell/. Beast and nlohmann-json stay in its .cc files.
find_package(Boost 1.74 REQUIRED COMPONENTS system)
find_package(Threads REQUIRED)
file(GLOB cell_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/rebarcell-cell/*.cc)
list(FILTER cell_srcs EXCLUDE REGEX "/main\\.cc$")
add_library(rebarcell_cell_sim STATIC ${cell_srcs})
target_include_directories(rebarcell_cell_sim PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(rebarcell_cell_sim PUBLIC rebarcell_formats
  PRIVATE rebarcell_storage nlohmann_json::nlohmann_json Boost::system Threads::Threads)
add_executable(rebarcell-cell ${CMAKE_CURRENT_SOURCE_DIR}/rebarcell-cell/main.cc)
target_link_libraries(rebarcell-cell PRIVATE rebarcell_cell_sim)
