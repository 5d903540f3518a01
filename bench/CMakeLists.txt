find_package(benchmark REQUIRED)
# Benchmarks: bench/<name>_bench.cc -> build/bin/bench_<name>. Not part of ctest; run by ./run bench.
file(GLOB bench_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cc)
foreach(src ${bench_srcs})
  get_filename_component(n ${src} NAME_WE)
  string(REGEX REPLACE "_bench$" "" n ${n})
  add_executable(bench_${n} ${src})
  target_link_libraries(bench_${n} PRIVATE rebarcell_formats benchmark::benchmark)
  target_compile_definitions(bench_${n} PRIVATE REBARCELL_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    REBARCELL_SHARED_DIR_DEFAULT="${REBARCELL_SHARED_DIR}")
endforeach()
# Benchmarks that need extra libraries (e.g. KDL) are added by name here by their owners.
file(GLOB _bench_extra CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cmake)
foreach(f ${_bench_extra})
  include(${f})
endforeach()
