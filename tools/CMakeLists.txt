find_package(nlohmann_json 3 REQUIRED)
# The command-line program. Each subcommand family lives in its own file (cmd_*.cc).
file(GLOB cli_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/rebarcell/*.cc)
add_executable(rebarcell ${cli_srcs})
target_link_libraries(rebarcell PRIVATE rebarcell_formats nlohmann_json::nlohmann_json)
target_compile_definitions(rebarcell PRIVATE REBARCELL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
