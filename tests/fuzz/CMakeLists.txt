# libFuzzer target for the IFC reader. The main build uses g++, libFuzzer needs clang: the
# fuzzer is compiled by a ctest test that calls clang++ directly on the reader sources, with
# the seven shared IFC files copied into a corpus under the build directory.
find_program(REBARCELL_CLANGXX NAMES clang++ clang++-16 clang++-15 clang++-14)
if(REBARCELL_CLANGXX)
  add_test(NAME fuzz.ifc_reader
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/build_and_run.sh ${PROJECT_SOURCE_DIR}
            ${PROJECT_BINARY_DIR}/fuzz/ifc ${REBARCELL_SHARED_DIR}/data/ifc 45)
  # Compile (~1 min) + 45 s of fuzzing.
  set_tests_properties(fuzz.ifc_reader PROPERTIES TIMEOUT 400
    ENVIRONMENT "FUZZ_CXX=${REBARCELL_CLANGXX}")
else()
  message(STATUS "clang++ not found: the IFC fuzz test is not added")
endif()
