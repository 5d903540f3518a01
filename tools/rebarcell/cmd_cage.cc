// Stub until the feature lands: says so plainly and exits 2, so that no caller mistakes a
// missing feature for a result. Replace this file with the real subcommand.
#include <cstdio>

#include "tools/rebarcell/commands.h"

namespace rebarcell::cli {
int RunCage(const Args&) {
  std::fprintf(stderr, "rebarcell cage: not implemented yet (issue [F])\n");
  return 2;
}
}  // namespace rebarcell::cli
