find_package(GTest REQUIRED)
include(GoogleTest)

# One test binary per source folder: tests/<folder>/*_test.cc links the folder's library.
# Pairs of (folder under tests/, library it links). Tests from kinematics on link formats too,
# so that they can read cells/default.json and cage files instead of repeating their numbers.
set(_test_dirs
  core/geometry    rebarcell_geometry
  core/model       rebarcell_model
  core/kinematics  rebarcell_formats
  core/collision   rebarcell_formats
  core/planning    rebarcell_formats
  core/sequencing  rebarcell_formats
  core/formats     rebarcell_formats
  storage          rebarcell_storage
  api              rebarcell_api
  server           rebarcell_server
  tools            rebarcell_formats)

list(LENGTH _test_dirs _n)
math(EXPR _last "${_n} - 1")
foreach(i RANGE 0 ${_last} 2)
  math(EXPR j "${i} + 1")
  list(GET _test_dirs ${i} dir)
  list(GET _test_dirs ${j} lib)
  file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/*_test.cc)
  if(NOT srcs)
    continue()
  endif()
  string(REPLACE "/" "_" name ${dir})
  add_executable(test_${name} ${srcs})
  target_link_libraries(test_${name} PRIVATE ${lib} GTest::gtest GTest::gmock GTest::gtest_main)
  target_compile_definitions(test_${name} PRIVATE
    REBARCELL_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    REBARCELL_BINARY_DIR="${PROJECT_BINARY_DIR}"
    REBARCELL_SHARED_DIR_DEFAULT="${REBARCELL_SHARED_DIR}")
  gtest_discover_tests(test_${name} TEST_PREFIX "${name}." DISCOVERY_TIMEOUT 60
    PROPERTIES TIMEOUT 900)
endforeach()
# The CLI tests run build/bin/rebarcell: build it first.
if(TARGET test_tools)
  add_dependencies(test_tools rebarcell)
endif()

# Folders with their own CMakeLists (integration, end-to-end, fuzz) add themselves here.
file(GLOB _extra CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*/CMakeLists.txt)
foreach(f ${_extra})
  get_filename_component(d ${f} DIRECTORY)
  add_subdirectory(${d})
endforeach()
