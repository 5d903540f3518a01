// rebarcell kin fk | ik: forward and inverse kinematics of one arm of the cell (the IRB 1200 of
// cells/default.json unless --cell says otherwise), alone, in its base frame.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <numbers>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/formats/cell_json.h"
#include "core/kinematics/cell_model.h"
#include "core/kinematics/opw_ik.h"
#include "tools/rebarcell/commands.h"

namespace rebarcell::cli {
namespace {

constexpr const char* kKinUsage =
    "usage: rebarcell kin fk --q j1,...,j6 [--deg] [--cell FILE] [--robot 1|2|3]\n"
    "       rebarcell kin ik --xyz-m x,y,z --quat-wxyz w,x,y,z [--seed-q j1,...,j6]\n"
    "                        [--cell FILE] [--robot 1|2|3]\n"
    "fk prints the tool0 (flange) pose in the arm's base frame: {\"xyz_m\":[..],\"quat_wxyz\":[..]}.\n"
    "ik prints every solution within the joint limits, closest to the seed first (radians):\n"
    "{\"status\":\"...\",\"solutions\":[[q1,...,q6],...]}; exit 1 when there is none.\n"
    "       rebarcell kin frames --q27 v1,...,v27 [--cell FILE]\n"
    "frames prints every frame (bridge, gantry, base, link_1..link_6, tool0, tcp) of the three\n"
    "robots in the cell frame for a whole cell state (CellModel joint order, metres and radians),\n"
    "as 4x4 row-major matrices: {\"robots\":[{\"base\":[16 numbers],...},...]}. The dashboard's\n"
    "JavaScript kinematics is tested against it.\n"
    "The cell defaults to $REBARCELL_CELL, else cells/default.json of the source tree.\n";

int Usage(const std::string& why) {
  std::fprintf(stderr, "rebarcell kin: %s\n%s", why.c_str(), kKinUsage);
  return 2;
}

// Parses "a,b,c" into exactly n finite numbers.
std::optional<std::vector<double>> ParseList(const std::string& text, std::size_t n) {
  std::vector<double> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    char* end = nullptr;
    const double v = std::strtod(item.c_str(), &end);
    if (item.empty() || end == item.c_str() || *end != '\0' || !std::isfinite(v)) return std::nullopt;
    out.push_back(v);
  }
  if (out.size() != n) return std::nullopt;
  return out;
}

nlohmann::json Array(const double* v, int n) {
  nlohmann::json a = nlohmann::json::array();
  for (int i = 0; i < n; ++i) a.push_back(v[i]);
  return a;
}

}  // namespace

// rebarcell kin frames --q27 ...: every frame of every robot for one cell state.
int RunKinFrames(const Args& args) {
  std::optional<std::string> q_text, cell_path;
  for (std::size_t i = 1; i < args.size(); ++i) {
    if (i + 1 >= args.size()) return Usage("option " + args[i] + " needs a value");
    if (args[i] == "--q27") q_text = args[++i];
    else if (args[i] == "--cell") cell_path = args[++i];
    else return Usage("unknown option '" + args[i] + "'");
  }
  if (!q_text) return Usage("frames needs --q27 v1,...,v27");
  const auto q = ParseList(*q_text, kinematics::kCellDof);
  if (!q) return Usage("--q27 needs 27 comma-separated finite numbers, got '" + *q_text + "'");
  if (!cell_path) {
    if (const char* env = std::getenv("REBARCELL_CELL")) cell_path = env;
    else cell_path = std::string(REBARCELL_SOURCE_DIR) + "/cells/default.json";
  }
  const kinematics::CellModel cell = formats::LoadCellModel(*cell_path);
  kinematics::CellQ q_cell;
  for (int i = 0; i < kinematics::kCellDof; ++i) q_cell[i] = (*q)[static_cast<std::size_t>(i)];
  const auto frames = cell.ComputeFrames(q_cell);
  nlohmann::json robots = nlohmann::json::array();
  for (const auto& rf : frames) {
    nlohmann::json one = nlohmann::json::object();
    for (int f = 0; f < kinematics::kNumFrames; ++f) {
      const auto& X = rf.X_Cell[static_cast<std::size_t>(f)];
      nlohmann::json m = nlohmann::json::array();
      for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) m.push_back(X.rotation()(r, c));
        m.push_back(X.translation()[r]);
      }
      for (double v : {0.0, 0.0, 0.0, 1.0}) m.push_back(v);
      one[kinematics::ToString(static_cast<kinematics::Frame>(f))] = std::move(m);
    }
    robots.push_back(std::move(one));
  }
  std::printf("%s\n", nlohmann::json{{"robots", robots}}.dump().c_str());
  return 0;
}

int RunKin(const Args& args) {
  if (args.empty() || args[0] == "--help" || args[0] == "-h") {
    std::fputs(kKinUsage, args.empty() ? stderr : stdout);
    return args.empty() ? 2 : 0;
  }
  const std::string sub = args[0];
  if (sub == "frames") return RunKinFrames(args);
  if (sub != "fk" && sub != "ik") return Usage("unknown subcommand '" + sub + "'");
  std::optional<std::string> q_text, xyz_text, quat_text, seed_text, cell_path;
  bool deg = false;
  int robot = 1;
  for (std::size_t i = 1; i < args.size(); ++i) {
    const std::string& a = args[i];
    auto value = [&](std::optional<std::string>& out) {
      if (i + 1 >= args.size()) return false;
      out = args[++i];
      return true;
    };
    bool ok = true;
    if (a == "--q") ok = value(q_text);
    else if (a == "--xyz-m") ok = value(xyz_text);
    else if (a == "--quat-wxyz") ok = value(quat_text);
    else if (a == "--seed-q") ok = value(seed_text);
    else if (a == "--cell") ok = value(cell_path);
    else if (a == "--deg") deg = true;
    else if (a == "--robot") {
      std::optional<std::string> r;
      ok = value(r);
      if (ok) {
        if (*r == "1" || *r == "2" || *r == "3") robot = std::stoi(*r);
        else return Usage("--robot must be 1, 2 or 3, got '" + *r + "'");
      }
    } else {
      return Usage("unknown option '" + a + "'");
    }
    if (!ok) return Usage("option " + a + " needs a value");
  }
  if (!cell_path) {
    if (const char* env = std::getenv("REBARCELL_CELL")) cell_path = env;
    else cell_path = std::string(REBARCELL_SOURCE_DIR) + "/cells/default.json";
  }
  const kinematics::CellModel cell = formats::LoadCellModel(*cell_path);
  const kinematics::OpwArm& arm = cell.opw_arm(robot - 1);

  if (sub == "fk") {
    if (!q_text) return Usage("fk needs --q j1,...,j6");
    if (xyz_text || quat_text || seed_text) return Usage("fk takes only --q, --deg, --cell, --robot");
    const auto q = ParseList(*q_text, 6);
    if (!q) return Usage("--q needs 6 comma-separated finite numbers, got '" + *q_text + "'");
    kinematics::ArmQ qa;
    for (int j = 0; j < 6; ++j) qa[j] = (*q)[j] * (deg ? std::numbers::pi / 180.0 : 1.0);
    if (!arm.WithinLimits(qa)) {
      std::fprintf(stderr, "rebarcell kin fk: warning: q is outside the joint limits\n");
    }
    const geometry::RigidTransform X = kinematics::OpwForward(arm.params, qa);
    const Eigen::Vector4d quat = X.quaternion_wxyz();
    nlohmann::json out;
    out["xyz_m"] = Array(X.translation().data(), 3);
    out["quat_wxyz"] = Array(quat.data(), 4);
    std::printf("%s\n", out.dump().c_str());
    return 0;
  }

  if (deg) return Usage("--deg applies to fk only (ik prints radians)");
  if (!xyz_text || !quat_text) return Usage("ik needs --xyz-m x,y,z and --quat-wxyz w,x,y,z");
  if (q_text) return Usage("ik takes --seed-q, not --q");
  const auto xyz = ParseList(*xyz_text, 3);
  if (!xyz) return Usage("--xyz-m needs 3 comma-separated finite numbers, got '" + *xyz_text + "'");
  const auto quat = ParseList(*quat_text, 4);
  if (!quat) return Usage("--quat-wxyz needs 4 comma-separated finite numbers, got '" + *quat_text + "'");
  kinematics::ArmQ seed = kinematics::ArmQ::Zero();
  if (seed_text) {
    const auto s = ParseList(*seed_text, 6);
    if (!s) return Usage("--seed-q needs 6 comma-separated finite numbers (radians)");
    for (int j = 0; j < 6; ++j) seed[j] = (*s)[j];
  }
  const Eigen::Vector4d wxyz((*quat)[0], (*quat)[1], (*quat)[2], (*quat)[3]);
  if (std::abs(wxyz.norm() - 1.0) > 1e-6) {
    std::fprintf(stderr, "rebarcell kin ik: --quat-wxyz is not a unit quaternion (|q| = %.17g)\n",
                 wxyz.norm());
    return 1;
  }
  const geometry::RigidTransform X = geometry::RigidTransform::FromQuaternionWxyz(
      wxyz, Eigen::Vector3d((*xyz)[0], (*xyz)[1], (*xyz)[2]));
  const kinematics::IkResult r = kinematics::SolveOpwIk(arm, X, seed);
  nlohmann::json out;
  out["status"] = kinematics::ToString(r.status);
  out["solutions"] = nlohmann::json::array();
  for (const kinematics::ArmQ& s : r.solutions) out["solutions"].push_back(Array(s.data(), 6));
  std::printf("%s\n", out.dump().c_str());
  return r.solutions.empty() ? 1 : 0;
}

}  // namespace rebarcell::cli
