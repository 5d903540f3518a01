// Stub until the feature lands: says so plainly and exits 2, so that no caller mistakes a
// missing feature for a result. Replace this file with the real subcommand.
#include <cstdio>

#include "tools/rebarcell/commands.h"

namespace rebarcell::cli {
int RunKin(const Args&) {
  std::fprintf(stderr, "rebarcell kin: not implemented yet (issue [K])\n");
  return 2;
}
}  // namespace rebarcell::cli
