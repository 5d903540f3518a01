find_package(Boost 1.74 REQUIRED COMPONENTS system)
# Beast/Asio stay inside server/ .cc files.
rebarcell_module(rebarcell_server DEPS rebarcell_api PRIVATE_DEPS Boost::system)
