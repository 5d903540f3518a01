#pragma once
// ABB RAPID MultiMove export (docs/formats/rapid.md): one module per robot task (T_ROB1, T_ROB2,
// T_ROB3) from a program (program_json.h). Every move of the program is a MoveAbsJ inside a
// synchronized section (SyncMoveOn / SyncMoveOff, the same syncident names in the same order in
// all three tasks, \ID on every move), jointtargets in degrees, the gantry axes as the external
// axes eax_a / eax_b / eax_c in millimetres (eax_d..f unused: 9E9), the plan's timing as \T on
// each move, WaitSyncTask at every bar boundary, and the tool actions as calls to procedures
// that the cell integrator provides (names below).

#include <string>
#include <string_view>
#include <vector>

#include "core/formats/problem.h"
#include "core/formats/program_json.h"
#include "core/kinematics/cell_model.h"

namespace rebarcell::formats {

// Names the generated modules use and the integrator's module must declare (docs/formats/rapid.md).
inline constexpr std::string_view kRapidCloseGripper = "RcCloseGripper";  // PROC, no arguments
inline constexpr std::string_view kRapidOpenGripper = "RcOpenGripper";    // PROC, no arguments
inline constexpr std::string_view kRapidTie = "RcTie";                    // PROC (num tie_id)
inline constexpr std::string_view kRapidBarStart = "RcBarStart";          // PROC (num bar_id), T_ROB1
inline constexpr std::string_view kRapidBarDone = "RcBarDone";            // PROC (num bar_id), T_ROB1
inline constexpr std::string_view kRapidGripperTool = "rcGripper";        // PERS tooldata, T_ROB1/3
inline constexpr std::string_view kRapidTyingTool = "rcTyingTool";        // PERS tooldata, T_ROB2

// Options of the RAPID export. Value type.
struct RapidOptions {
  // Speed of the first move of each bar, to the bar's first configuration (home), which has no
  // plan time: TCP mm/s, orientation deg/s, linear external axes mm/s, rotational deg/s.
  double to_start_tcp_mm_per_s = 100.0;
  double to_start_orient_deg_per_s = 30.0;
  double to_start_linear_eax_mm_per_s = 200.0;
  // Zone of the moves inside a step ("z0": 0.3 mm); the last move of every step is `fine`
  // (the plan's segments end at rest).
  std::string inner_zone = "z0";
  // ProgramContentHash(program), which the module headers and the README name. Empty: computed
  // here, which serializes the whole program once more; a caller that has just written the
  // program JSON passes the hash it wrote (ExportPrograms does).
  std::string program_hash;
};

// One generated file.
struct RapidFile {
  std::string task;  // "T_ROB1", "T_ROB2", "T_ROB3"; empty for README.md
  std::string file_name;
  std::string text;
};

// The result of WriteRapid: three modules and a README when `problems` has no error.
struct RapidExport {
  std::vector<RapidFile> files;
  std::vector<Problem> problems;
};

// Writes the program as three RAPID modules (T_ROB1.mod, T_ROB2.mod, T_ROB3.mod, robot r + 1 ->
// T_ROBr+1) and README.md. Refuses (problems, no files) a program whose joint names differ from
// `cell`'s, a joint value outside `cell`'s limits (pointer of the value in the program
// document), or two consecutive samples with the same time but different configurations (more
// than 1e-9 apart). Numbers: arm joints in degrees with 4 decimals, gantry axes in mm with 2,
// rounded inwards when rounding would cross a limit. Thread-safe (pure function).
RapidExport WriteRapid(const ProgramDocument& program, const kinematics::CellModel& cell,
                       const RapidOptions& options = {});

}  // namespace rebarcell::formats
