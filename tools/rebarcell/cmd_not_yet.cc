// Subcommands whose feature has not landed yet. Each says so plainly and exits 2, so that no
// caller mistakes a missing feature for a result. Remove an entry when its cmd_*.cc lands.
#include <cstdio>

#include "tools/rebarcell/commands.h"

namespace rebarcell::cli {
namespace {
int NotYet(const char* what, const char* issue) {
  std::fprintf(stderr, "rebarcell %s: not implemented yet (tracked in issue %s)\n", what, issue);
  return 2;
}
}  // namespace

int RunKin(const Args&) { return NotYet("kin", "[K]"); }
int RunImport(const Args&) { return NotYet("import", "[IO]"); }
int RunPlanBar(const Args&) { return NotYet("plan-bar", "[P1]"); }
int RunPlan(const Args&) { return NotYet("plan", "[P2]"); }
int RunVerify(const Args&) { return NotYet("verify", "[P1]/[P2]"); }
int RunSequence(const Args&) { return NotYet("sequence", "[S]"); }
int RunExport(const Args&) { return NotYet("export", "[IO]"); }
int RunCage(const Args&) { return NotYet("cage", "[F]"); }

}  // namespace rebarcell::cli
