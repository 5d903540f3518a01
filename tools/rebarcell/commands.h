#pragma once
// Subcommand entry points of the `rebarcell` CLI. Each returns the process exit code:
// 0 success, 1 the input is invalid or the result is negative (e.g. a plan that fails
// verification), 2 wrong usage. `args` excludes the program name and the family word.

#include <string>
#include <vector>

namespace rebarcell::cli {

using Args = std::vector<std::string>;

int RunCage(const Args& args);      // cage generate | info | validate   (cmd_cage.cc)
int RunKin(const Args& args);       // kin fk | ik                        (cmd_kin.cc)
int RunImport(const Args& args);    // import FILE.ifc                    (cmd_import.cc)
int RunPlanBar(const Args& args);   // plan-bar CAGE --bar ID             (cmd_plan.cc)
int RunPlan(const Args& args);      // plan CAGE                          (cmd_plan.cc)
int RunVerify(const Args& args);    // verify CAGE PLAN                   (cmd_plan.cc)
int RunSequence(const Args& args);  // sequence CAGE                      (cmd_sequence.cc)
int RunExport(const Args& args);    // export PLAN --format F             (cmd_export.cc)

}  // namespace rebarcell::cli
