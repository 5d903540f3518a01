#pragma once
// A problem found in user input (a cage file, a cell file, an IFC export), with where it is.
// Readers return every problem at once rather than stopping at the first.

#include <string>
#include <vector>

namespace rebarcell::formats {

enum class Severity { kError, kWarning };

struct Problem {
  Severity severity = Severity::kError;
  // Where: a JSON pointer ("/bars/3/diameter_mm") for JSON input, or "line 120, #345
  // IFCSWEPTDISKSOLID" for IFC (STEP) input. Empty for the file as a whole.
  std::string where;
  std::string message;
};

inline bool HasErrors(const std::vector<Problem>& problems) {
  for (const auto& p : problems) {
    if (p.severity == Severity::kError) return true;
  }
  return false;
}

}  // namespace rebarcell::formats
