// rebarcell: command-line front end of the planning library. See README.md for usage.
#include <cstdio>
#include <exception>
#include <string>
#include <string_view>

#include "tools/rebarcell/commands.h"

namespace {

constexpr const char* kUsage =
    "usage: rebarcell <command> [options]\n"
    "\n"
    "commands:\n"
    "  cage generate rc1..rc6|mini [--variant V] [-o FILE]    generate a reference cage (V: helix, jig)\n"
    "  cage info FILE [--json]                                summary of a cage (JSON or IFC)\n"
    "  cage validate FILE                                     list every problem; exit 1 if invalid\n"
    "  kin fk --q j1,...,j6 [--deg]                           IRB 1200 flange pose in its base frame\n"
    "  kin ik --xyz-m x,y,z --quat-wxyz w,x,y,z               every IK solution within limits\n"
    "  import FILE.ifc -o cage.json [--report report.json]    import reinforcement from IFC\n"
    "  plan-bar CAGE --bar ID [--seed N] [-o FILE] [--json]   plan and verify one bar\n"
    "  plan CAGE [--threads N] [--seed S] -o plan.json        plan a whole cage\n"
    "  verify CAGE PLAN                                       verify a plan independently\n"
    "  sequence CAGE -o cage-with-sequence.json               generate order, grips and ties\n"
    "  export PLAN --format rapid|program|bvbs -o DIR         write programs for the cell\n";

}  // namespace

int main(int argc, char** argv) {
  using namespace rebarcell::cli;
  if (argc < 2 || std::string_view(argv[1]) == "--help" || std::string_view(argv[1]) == "-h") {
    std::fputs(kUsage, argc < 2 ? stderr : stdout);
    return argc < 2 ? 2 : 0;
  }
  const std::string command = argv[1];
  const Args args(argv + 2, argv + argc);
  try {
    if (command == "cage") return RunCage(args);
    if (command == "kin") return RunKin(args);
    if (command == "import") return RunImport(args);
    if (command == "plan-bar") return RunPlanBar(args);
    if (command == "plan") return RunPlan(args);
    if (command == "verify") return RunVerify(args);
    if (command == "sequence") return RunSequence(args);
    if (command == "export") return RunExport(args);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "rebarcell %s: %s\n", command.c_str(), e.what());
    return 1;
  }
  std::fprintf(stderr, "rebarcell: unknown command '%s'\n\n%s", command.c_str(), kUsage);
  return 2;
}
