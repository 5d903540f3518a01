// Stub until the feature lands: says so plainly and exits 2, so that no caller mistakes a
// missing feature for a result. Replace this file with the real subcommand.
#include <cstdio>

#include "tools/rebarcell/commands.h"

namespace rebarcell::cli {
int RunSequence(const Args&) {
  std::fprintf(stderr, "rebarcell sequence: not implemented yet (issue [S])\n");
  return 2;
}
}  // namespace rebarcell::cli
