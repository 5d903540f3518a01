cmake_minimum_required(VERSION 3.25)
project(rebarcell LANGUAGES CXX VERSION 0.1.0)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)

add_compile_options(-Wall -Wextra -Wpedantic)
if(DEFINED ENV{CI} AND "$ENV{CI}" STREQUAL "true")
  add_compile_options(-Werror)
endif()

# Where the read-only shared data (IFC files, notes) lives; tests read it from here.
set(REBARCELL_SHARED_DIR "${PROJECT_SOURCE_DIR}/../shared" CACHE PATH "shared/ folder beside the checkout")

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Threads REQUIRED)

include(cmake/RebarcellModule.cmake)

# Dependency direction (ARCHITECTURE.md §2), enforced by the links below:
# geometry <- model <- kinematics <- collision <- planning <- sequencing <- formats <- api <- server;
# storage depends on core value types only.
add_subdirectory(core/geometry)
add_subdirectory(core/model)
add_subdirectory(core/kinematics)
add_subdirectory(core/collision)
add_subdirectory(core/planning)
add_subdirectory(core/sequencing)
add_subdirectory(core/formats)
add_subdirectory(storage)
add_subdirectory(api)
add_subdirectory(server)
add_subdirectory(tools)

enable_testing()
add_subdirectory(tests)
add_subdirectory(bench)
