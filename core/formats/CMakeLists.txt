find_package(nlohmann_json 3 REQUIRED)
# nlohmann-json stays inside core/formats .cc files and api/.
rebarcell_module(rebarcell_formats DEPS rebarcell_sequencing PRIVATE_DEPS nlohmann_json::nlohmann_json)
