// rebarcell-cell: the cell PC simulator (docs/cell-simulator.md).
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>
#include <vector>

#include "tools/rebarcell-cell/cell_runner.h"

namespace {

constexpr const char* kUsage =
    "usage: rebarcell-cell --server URL --token T --cell ID [options]\n"
    "\n"
    "Long-polls URL for the cell's next approved program, checks its hash, starts an execution,\n"
    "runs it in simulated time and reports its events (docs/cell-simulator.md).\n"
    "\n"
    "  --server URL            http://HOST:PORT of rebarcell-server\n"
    "  --token T               a cell token bound to ID (or env REBARCELL_CELL_TOKEN)\n"
    "  --cell ID               the cell's name\n"
    "  --time-scale X          simulated seconds per wall second (default 20)\n"
    "  --state-dir DIR         journal and program (default var/cell-ID)\n"
    "  --once                  exit after one execution (0 complete, 10 stopped on a fault)\n"
    "  --seed N                seed for --fail-tie-prob and the retry jitter (default 1)\n"
    "  --fail-tie-prob P       each tie fails with probability P\n"
    "  --fail-tie ID           tie ID fails (repeatable)\n"
    "  --displace-bar ID       bar ID ends up 20 mm off when placed (repeatable)\n"
    "  --estop-at-s T          e-stop at simulated time T, released 3 s later\n"
    "  --disconnect-at-s T     drop the connection at simulated time T (a batch in flight is left\n"
    "                          unanswered); the link stays down --disconnect-for-s S wall seconds (2)\n"
    "  --crash-at-s T          exit hard (std::_Exit(86)) at simulated time T, once per execution\n"
    "  --poll-wait-s N         long-poll wait (default 50)\n"
    "  --batch N               events per request (default 200)\n"
    "  --backoff-max-s S       longest retry delay (default 5)\n"
    "  --verbose               log every step too\n";

bool ParseDouble(const std::string& s, double& out) {
  char* end = nullptr;
  out = std::strtod(s.c_str(), &end);
  return !s.empty() && end == s.c_str() + s.size() && std::isfinite(out);
}

bool ParseInt(const std::string& s, std::int64_t& out) {
  auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), out);
  return ec == std::errc() && p == s.data() + s.size();
}

}  // namespace

int main(int argc, char** argv) {
  using namespace rebarcell::cell;
  CellOptions o;
  std::vector<std::string> args(argv + 1, argv + argc);
  auto fail = [](const std::string& msg) {
    std::fprintf(stderr, "rebarcell-cell: %s\n\n%s", msg.c_str(), kUsage);
    return kExitUsage;
  };
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "-h" || a == "--help") {
      std::fputs(kUsage, stdout);
      return 0;
    }
    if (a == "--once") { o.once = true; continue; }
    if (a == "--verbose") { o.verbose = true; continue; }
    if (i + 1 >= args.size()) return fail(a + " needs a value");
    const std::string v = args[++i];
    double d = 0.0;
    std::int64_t n = 0;
    if (a == "--server") o.server = v;
    else if (a == "--token") o.token = v;
    else if (a == "--cell") o.cell = v;
    else if (a == "--state-dir") o.state_dir = v;
    else if (a == "--time-scale") {
      if (!ParseDouble(v, d) || d <= 0.0) return fail("--time-scale: expected a positive number, got '" + v + "'");
      o.time_scale = d;
    } else if (a == "--seed") {
      if (!ParseInt(v, n) || n < 0) return fail("--seed: expected an integer >= 0, got '" + v + "'");
      o.faults.seed = static_cast<std::uint64_t>(n);
    } else if (a == "--fail-tie-prob") {
      if (!ParseDouble(v, d) || d < 0.0 || d > 1.0) return fail("--fail-tie-prob: expected a probability in [0, 1], got '" + v + "'");
      o.faults.fail_tie_prob = d;
    } else if (a == "--fail-tie") {
      if (!ParseInt(v, n) || n < 0) return fail("--fail-tie: expected a tie id, got '" + v + "'");
      o.faults.fail_ties.push_back(n);
    } else if (a == "--displace-bar") {
      if (!ParseInt(v, n) || n < 0) return fail("--displace-bar: expected a bar id, got '" + v + "'");
      o.faults.displace_bars.push_back(n);
    } else if (a == "--estop-at-s" || a == "--disconnect-at-s" || a == "--crash-at-s" || a == "--disconnect-for-s" ||
               a == "--backoff-max-s") {
      if (!ParseDouble(v, d) || d < 0.0) return fail(a + ": expected seconds >= 0, got '" + v + "'");
      if (a == "--estop-at-s") o.faults.estop_at_s = d;
      else if (a == "--disconnect-at-s") o.disconnect_at_s = d;
      else if (a == "--crash-at-s") o.crash_at_s = d;
      else if (a == "--disconnect-for-s") o.disconnect_for_s = d;
      else if (d > 0.0) o.backoff_max_s = d;
      else return fail("--backoff-max-s must be > 0");
    } else if (a == "--poll-wait-s") {
      if (!ParseInt(v, n) || n < 0 || n > 60) return fail("--poll-wait-s: expected 0..60, got '" + v + "'");
      o.poll_wait_s = static_cast<int>(n);
    } else if (a == "--batch") {
      if (!ParseInt(v, n) || n < 1 || n > 1000) return fail("--batch: expected 1..1000, got '" + v + "'");
      o.max_batch = static_cast<std::size_t>(n);
    } else {
      return fail("unknown option '" + a + "'");
    }
  }
  if (o.token.empty()) {
    if (const char* t = std::getenv("REBARCELL_CELL_TOKEN")) o.token = t;
  }
  if (o.server.empty()) return fail("--server is required");
  if (o.token.empty()) return fail("--token (or REBARCELL_CELL_TOKEN) is required");
  if (o.cell.empty()) return fail("--cell is required");
  for (char c : o.cell) {
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '.'))
      return fail("--cell: a cell name has letters, digits, '-', '_' and '.' only, got '" + o.cell + "'");
  }
  if (o.state_dir.empty()) o.state_dir = "var/cell-" + o.cell;
  return RunCell(o, stderr);
}
