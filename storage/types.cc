#include "storage/types.h"

#include <array>
#include <utility>

#include "storage/result.h"

namespace rebarcell::storage {
namespace {

template <typename E, std::size_t N>
std::optional<E> Parse(const std::array<std::pair<E, std::string_view>, N>& names,
                       std::string_view name) {
  for (const auto& [e, n] : names) {
    if (n == name) return e;
  }
  return std::nullopt;
}

template <typename E, std::size_t N>
std::string_view Name(const std::array<std::pair<E, std::string_view>, N>& names, E e) {
  for (const auto& [v, n] : names) {
    if (v == e) return n;
  }
  return "unknown";
}

constexpr std::array<std::pair<JobState, std::string_view>, 5> kJobStates = {{
    {JobState::kQueued, "queued"},
    {JobState::kRunning, "running"},
    {JobState::kSucceeded, "succeeded"},
    {JobState::kFailed, "failed"},
    {JobState::kCancelled, "cancelled"},
}};
constexpr std::array<std::pair<Role, std::string_view>, 3> kRoles = {{
    {Role::kViewer, "viewer"},
    {Role::kEngineer, "engineer"},
    {Role::kCell, "cell"},
}};
constexpr std::array<std::pair<ProgramFormat, std::string_view>, 3> kFormats = {{
    {ProgramFormat::kJson, "json"},
    {ProgramFormat::kRapid, "rapid"},
    {ProgramFormat::kBvbs, "bvbs"},
}};
constexpr std::array<std::pair<ExecutionState, std::string_view>, 5> kExecutionStates = {{
    {ExecutionState::kRunning, "running"},
    {ExecutionState::kPaused, "paused"},
    {ExecutionState::kSucceeded, "succeeded"},
    {ExecutionState::kFailed, "failed"},
    {ExecutionState::kCancelled, "cancelled"},
}};
constexpr std::array<std::pair<BarState, std::string_view>, 8> kBarStates = {{
    {BarState::kPlanned, "planned"},
    {BarState::kApproved, "approved"},
    {BarState::kRequested, "requested"},
    {BarState::kPicked, "picked"},
    {BarState::kPlaced, "placed"},
    {BarState::kTying, "tying"},
    {BarState::kTied, "tied"},
    {BarState::kFailed, "failed"},
}};
// The current names first (ToString finds the first), then the older names.
constexpr std::array<std::pair<CellEventKind, std::string_view>, 17> kCellEventKinds = {{
    {CellEventKind::kProgramAccepted, "program_accepted"},
    {CellEventKind::kBarRequested, "bar_requested"},
    {CellEventKind::kBarPicked, "bar_picked"},
    {CellEventKind::kBarPlaced, "bar_placed"},
    {CellEventKind::kTieDone, "tie_made"},
    {CellEventKind::kTieFailed, "tie_failed"},
    {CellEventKind::kBarTied, "bar_done"},
    {CellEventKind::kBarFailed, "bar_failed"},
    {CellEventKind::kFault, "fault"},
    {CellEventKind::kEstop, "estop"},
    {CellEventKind::kResumed, "resumed"},
    {CellEventKind::kExecutionSucceeded, "program_complete"},
    {CellEventKind::kExecutionFailed, "program_failed"},
    {CellEventKind::kTieDone, "tie_done"},
    {CellEventKind::kBarTied, "bar_tied"},
    {CellEventKind::kExecutionSucceeded, "execution_succeeded"},
    {CellEventKind::kExecutionFailed, "execution_failed"},
}};

}  // namespace

const char* ToString(ErrorCode code) {
  switch (code) {
    case ErrorCode::kNotFound: return "not_found";
    case ErrorCode::kConflict: return "conflict";
    case ErrorCode::kStale: return "stale";
    case ErrorCode::kInvalidState: return "invalid_state";
    case ErrorCode::kInUse: return "in_use";
    case ErrorCode::kLeaseLost: return "lease_lost";
    case ErrorCode::kInvalidArgument: return "invalid_argument";
    case ErrorCode::kBusy: return "busy";
    case ErrorCode::kCorrupt: return "corrupt";
    case ErrorCode::kSchemaTooNew: return "schema_too_new";
    case ErrorCode::kIoError: return "io_error";
    case ErrorCode::kInternal: return "internal";
  }
  return "internal";
}

Clock SystemClock() {
  return [] {
    return std::chrono::time_point_cast<std::chrono::milliseconds>(
        std::chrono::system_clock::now());
  };
}

std::string_view ToString(JobState state) { return Name(kJobStates, state); }
std::string_view ToString(Role role) { return Name(kRoles, role); }
std::string_view ToString(ProgramFormat format) { return Name(kFormats, format); }
std::string_view ToString(ExecutionState state) { return Name(kExecutionStates, state); }
std::string_view ToString(BarState state) { return Name(kBarStates, state); }
std::string_view ToString(CellEventKind kind) { return Name(kCellEventKinds, kind); }
std::optional<JobState> ParseJobState(std::string_view n) { return Parse(kJobStates, n); }
std::optional<Role> ParseRole(std::string_view n) { return Parse(kRoles, n); }
std::optional<ProgramFormat> ParseProgramFormat(std::string_view n) { return Parse(kFormats, n); }
std::optional<ExecutionState> ParseExecutionState(std::string_view n) {
  return Parse(kExecutionStates, n);
}
std::optional<BarState> ParseBarState(std::string_view n) { return Parse(kBarStates, n); }
std::optional<CellEventKind> ParseCellEventKind(std::string_view n) {
  return Parse(kCellEventKinds, n);
}

bool CellEventNeedsBar(CellEventKind kind) {
  switch (kind) {
    case CellEventKind::kBarRequested:
    case CellEventKind::kBarPicked:
    case CellEventKind::kBarPlaced:
    case CellEventKind::kTieDone:
    case CellEventKind::kTieFailed:
    case CellEventKind::kBarTied:
    case CellEventKind::kBarFailed:
      return true;
    default:
      return false;
  }
}

bool CellEventMayHaveBar(CellEventKind kind) {
  return CellEventNeedsBar(kind) || kind == CellEventKind::kFault || kind == CellEventKind::kEstop;
}

bool CellEventPauses(CellEventKind kind) {
  return kind == CellEventKind::kTieFailed || kind == CellEventKind::kFault ||
         kind == CellEventKind::kEstop;
}

}  // namespace rebarcell::storage
