// libFuzzer target for the STEP reader and the IFC import. Built with clang by
// tests/fuzz/CMakeLists.txt (the main build uses g++); any crash, sanitizer report or leak fails.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "core/formats/ifc_import.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  const auto result = rebarcell::formats::ImportIfc(bytes, "fuzz.ifc");
  // Touch the results so that nothing is optimised away.
  std::size_t n = result.problems.size();
  if (result.cage) {
    for (const auto& b : result.cage->bars) n += b.centerline_Rebar.vertices.size();
  }
  return n == static_cast<std::size_t>(-1) ? 1 : 0;
}
