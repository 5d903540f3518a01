// Stub until the feature lands: says so plainly and exits 2, so that no caller mistakes a
// missing feature for a result. Replace this file with the real subcommand.
#include <cstdio>

#include "tools/rebarcell/commands.h"

namespace rebarcell::cli {
int RunPlanBar(const Args&) {
  std::fprintf(stderr, "rebarcell plan-bar: not implemented yet (issue [P1])\n");
  return 2;
}
int RunPlan(const Args&) {
  std::fprintf(stderr, "rebarcell plan: not implemented yet (issue [P2])\n");
  return 2;
}
int RunVerify(const Args&) {
  std::fprintf(stderr, "rebarcell verify: not implemented yet (issue [P1])\n");
  return 2;
}
}  // namespace rebarcell::cli
