find_package(Boost 1.74 REQUIRED COMPONENTS system)
# Beast/Asio stay inside server/ .cc files.
rebarcell_module(rebarcell_server DEPS rebarcell_api PRIVATE_DEPS Boost::system)
# The service binary: build/bin/rebarcell-server (main() in server/main/).
add_executable(rebarcell-server ${CMAKE_CURRENT_SOURCE_DIR}/main/server_main.cc)
target_link_libraries(rebarcell-server PRIVATE rebarcell_server)
