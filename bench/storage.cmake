# bench_storage links the storage module (bench/CMakeLists.txt links only formats by default).
target_link_libraries(bench_storage PRIVATE rebarcell_storage)
