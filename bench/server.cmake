# bench_server (bench/server_bench.cc): starts build/bin/rebarcell-server, drives it with wrk and
# Beast clients on loopback. Needs the server library (Beast headers) besides formats.
find_package(Boost 1.74 REQUIRED COMPONENTS system)
find_package(nlohmann_json 3 REQUIRED)
target_link_libraries(bench_server PRIVATE rebarcell_server Boost::system nlohmann_json::nlohmann_json)
target_compile_definitions(bench_server PRIVATE REBARCELL_BINARY_DIR="${PROJECT_BINARY_DIR}")
add_dependencies(bench_server rebarcell-server)
