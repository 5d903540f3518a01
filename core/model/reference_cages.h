#pragma once
// The six reference cages rc1 ... rc6 of ARCHITECTURE.md §6 (full detail in
// shared/notes/rebar-domain.md §6), generated parametrically and deterministically, each with
// its supplementary data (installation order, grips, ties, tie instructions). Cell scale 1:2.

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/model/cage.h"

namespace rebarcell::model {

// Names accepted by GenerateReferenceCage: "rc1" ... "rc6".
std::vector<std::string> ReferenceCageNames();

// Generates reference cage `name` ("rc1" ... "rc6") with its default parameters. `variant` is
// "" for the default; rc3 also accepts "helix" (one helix instead of the 31 hoops).
// Throws std::invalid_argument naming the bad name or variant.
Cage GenerateReferenceCage(std::string_view name, std::string_view variant = "");

}  // namespace rebarcell::model
