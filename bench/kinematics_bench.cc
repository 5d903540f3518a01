// Kinematics benchmark (bench/kinematics.md): FK, analytic IK with all solutions, one full
// workspace sample, and KDL's ChainIkSolverPos_LMA on the same 10 000 reachable poses, side by
// side in one run; prints the KDL / analytic time ratio and both success rates at the end.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <numbers>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>

#include "core/formats/cell_json.h"
#include "core/geometry/random_generator.h"
#include "core/kinematics/cell_model.h"
#include "core/kinematics/opw_ik.h"
#include "core/kinematics/sampling.h"

#ifdef REBARCELL_HAVE_KDL
#include <kdl/chain.hpp>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainiksolverpos_lma.hpp>
#include <kdl/frames.hpp>
#include <kdl/jntarray.hpp>
#endif

namespace {

using namespace rebarcell;
using kinematics::ArmQ;

constexpr int kNumPoses = 10000;
constexpr std::uint64_t kSeed = 20261213;

const kinematics::CellModel& Cell() {
  static const kinematics::CellModel cell =
      formats::LoadCellModel(std::string(REBARCELL_SOURCE_DIR) + "/cells/default.json");
  return cell;
}

struct PoseSet {
  std::vector<ArmQ> q;
  std::vector<geometry::RigidTransform> X;
};

// 10 000 reachable poses: FK of seeded random configurations within the joint limits.
const PoseSet& Poses() {
  static const PoseSet set = [] {
    PoseSet s;
    geometry::RandomGenerator rng(kSeed);
    const kinematics::OpwArm& arm = Cell().opw_arm(0);
    for (int i = 0; i < kNumPoses; ++i) {
      ArmQ q;
      for (int j = 0; j < 6; ++j) q[j] = rng.Uniform(arm.lower_rad[j], arm.upper_rad[j]);
      s.q.push_back(q);
      s.X.push_back(kinematics::OpwForward(arm.params, q));
    }
    return s;
  }();
  return set;
}

// A fixed seed for both solvers (a nominal working posture, not the pose's own q).
ArmQ NominalSeed() {
  ArmQ q;
  q << 0.0, 0.3, -0.3, 0.0, 0.6, 0.0;
  return q;
}

void BM_OpwForward(benchmark::State& state) {
  const auto& poses = Poses();
  const auto& params = Cell().opw_arm(0).params;
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(kinematics::OpwForward(params, poses.q[i]));
    i = (i + 1) % poses.q.size();
  }
}
BENCHMARK(BM_OpwForward);

void BM_AllFramesFk(benchmark::State& state) {
  // Every frame (bridge, gantry, base, link_1..6, tool0, tcp) of one robot in the cell frame.
  const auto& poses = Poses();
  std::size_t i = 0;
  kinematics::RobotQ q;
  q.head<3>() = Eigen::Vector3d(2.0, 1.5, 1.8);
  for (auto _ : state) {
    q.tail<6>() = poses.q[i];
    benchmark::DoNotOptimize(Cell().ComputeRobotFrames(0, q));
    i = (i + 1) % poses.q.size();
  }
}
BENCHMARK(BM_AllFramesFk);

void BM_OpwIkAllSolutions(benchmark::State& state) {
  const auto& poses = Poses();
  const kinematics::OpwArm& arm = Cell().opw_arm(0);
  const ArmQ seed = NominalSeed();
  kinematics::IkResult result;
  result.solutions.reserve(64);
  std::size_t i = 0;
  long solves = 0, successes = 0, solutions = 0;
  for (auto _ : state) {
    kinematics::SolveOpwIk(arm, poses.X[i], seed, kinematics::IkOptions{}, result);
    benchmark::DoNotOptimize(result.solutions.data());
    ++solves;
    // Success: a solution reproduces the pose (checked outside the timed region would need
    // pausing; the check is cheap next to IK and done for every solve).
    if (result.status == kinematics::IkStatus::kSuccess) {
      const auto Y = kinematics::OpwForward(arm.params, result.solutions.front());
      successes += Y.TranslationDistanceTo(poses.X[i]) <= 1e-9 && Y.RotationAngleTo(poses.X[i]) <= 1e-9;
      solutions += static_cast<long>(result.solutions.size());
    }
    i = (i + 1) % poses.X.size();
  }
  state.counters["success_rate"] = static_cast<double>(successes) / std::max(1L, solves);
  state.counters["solutions_per_pose"] = static_cast<double>(solutions) / std::max(1L, solves);
}
BENCHMARK(BM_OpwIkAllSolutions);

// IK alone, without the FK check above, so that the time per solve is IK only.
void BM_OpwIkAllSolutionsNoCheck(benchmark::State& state) {
  const auto& poses = Poses();
  const kinematics::OpwArm& arm = Cell().opw_arm(0);
  const ArmQ seed = NominalSeed();
  kinematics::IkResult result;
  result.solutions.reserve(64);
  std::size_t i = 0;
  for (auto _ : state) {
    kinematics::SolveOpwIk(arm, poses.X[i], seed, kinematics::IkOptions{}, result);
    benchmark::DoNotOptimize(result.solutions.data());
    i = (i + 1) % poses.X.size();
  }
}
BENCHMARK(BM_OpwIkAllSolutionsNoCheck);

// The 8 (at most) base solutions without their +-2 pi variants (IkOptions::
// include_2pi_variants = false): for callers that do not need the variants. Not the headline:
// it computes less than "all solutions".
void BM_OpwIkNoVariantsNoCheck(benchmark::State& state) {
  const auto& poses = Poses();
  const kinematics::OpwArm& arm = Cell().opw_arm(0);
  const ArmQ seed = NominalSeed();
  kinematics::IkOptions options;
  options.include_2pi_variants = false;
  kinematics::IkResult result;
  result.solutions.reserve(64);
  std::size_t i = 0;
  long solves = 0, solutions = 0;
  for (auto _ : state) {
    kinematics::SolveOpwIk(arm, poses.X[i], seed, options, result);
    benchmark::DoNotOptimize(result.solutions.data());
    ++solves;
    solutions += static_cast<long>(result.solutions.size());
    i = (i + 1) % poses.X.size();
  }
  state.counters["solutions_per_pose"] = static_cast<double>(solutions) / std::max(1L, solves);
}
BENCHMARK(BM_OpwIkNoVariantsNoCheck);

// The convenience overload that returns a fresh IkResult (one allocation per solve).
void BM_OpwIkAllSolutionsFreshResult(benchmark::State& state) {
  const auto& poses = Poses();
  const kinematics::OpwArm& arm = Cell().opw_arm(0);
  const ArmQ seed = NominalSeed();
  std::size_t i = 0;
  for (auto _ : state) {
    const kinematics::IkResult result = kinematics::SolveOpwIk(arm, poses.X[i], seed);
    benchmark::DoNotOptimize(result.solutions.data());
    i = (i + 1) % poses.X.size();
  }
}
BENCHMARK(BM_OpwIkAllSolutionsFreshResult);

void BM_WorkspaceSample(benchmark::State& state) {
  // One full seed-style sample: robot 1 at a TCP pointing down over the table, others still.
  const kinematics::CellModel& cell = Cell();
  const geometry::RigidTransform target(geometry::RotX(std::numbers::pi), Eigen::Vector3d(1.4, 1.5, 0.62));
  const kinematics::CellQ home = cell.home();
  geometry::RandomGenerator rng(kSeed);
  long tries = 0, samples = 0, ok = 0;
  for (auto _ : state) {
    const auto s = kinematics::SampleForTarget(cell, home, 0, target, kinematics::SamplingParams{}, rng);
    benchmark::DoNotOptimize(s.q.data());
    tries += s.tries;
    ++samples;
    ok += s.status == kinematics::SampleStatus::kSuccess;
  }
  state.counters["tries_per_sample"] = static_cast<double>(tries) / std::max(1L, samples);
  state.counters["success_rate"] = static_cast<double>(ok) / std::max(1L, samples);
}
BENCHMARK(BM_WorkspaceSample);

#ifdef REBARCELL_HAVE_KDL
// The KDL chain from the URDF joint origins of cells/default.json (irb1200.md §1.2), as
// kdl_parser builds it: a fixed root segment to joint_1's origin, then each joint followed by
// the origin of the next; the last segment ends at tool0.
KDL::Frame ToKdl(const geometry::RigidTransform& X) {
  const auto& R = X.rotation();
  const auto& p = X.translation();
  return KDL::Frame(KDL::Rotation(R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1), R(1, 2), R(2, 0),
                                  R(2, 1), R(2, 2)),
                    KDL::Vector(p.x(), p.y(), p.z()));
}

KDL::Chain BuildChain() {
  const auto& arm = Cell().robot(0).arm;
  KDL::Chain chain;
  chain.addSegment(KDL::Segment("base_link", KDL::Joint(KDL::Joint::None), ToKdl(arm.joints[0].X_ParentJoint)));
  for (int j = 0; j < 6; ++j) {
    const Eigen::Vector3d& a = arm.joints[j].axis;
    const KDL::Frame tip = j < 5 ? ToKdl(arm.joints[j + 1].X_ParentJoint) : ToKdl(arm.X_Link6Tool0);
    chain.addSegment(KDL::Segment("link_" + std::to_string(j + 1),
                                  KDL::Joint(KDL::Vector(0, 0, 0), KDL::Vector(a.x(), a.y(), a.z()),
                                             KDL::Joint::RotAxis),
                                  tip));
  }
  return chain;
}

void BM_KdlLmaIk(benchmark::State& state) {
  const auto& poses = Poses();
  const KDL::Chain chain = BuildChain();
  // MoveIt's KDL plugin defaults: eps 1e-5, 500 iterations (ChainIkSolverPos_LMA defaults).
  KDL::ChainIkSolverPos_LMA solver(chain, 1e-5, 500, 1e-15);
  KDL::ChainFkSolverPos_recursive fk(chain);
  const kinematics::OpwArm& arm = Cell().opw_arm(0);
  KDL::JntArray seed(6), out(6);
  const ArmQ s = NominalSeed();
  for (int j = 0; j < 6; ++j) seed(j) = s[j];
  std::size_t i = 0;
  long solves = 0, converged = 0, accurate = 0, in_limits = 0;
  double max_dp = 0, max_dr = 0;
  std::vector<KDL::Frame> targets;
  targets.reserve(poses.X.size());
  for (const auto& X : poses.X) targets.push_back(ToKdl(X));
  for (auto _ : state) {
    const int rc = solver.CartToJnt(seed, targets[i], out);
    benchmark::DoNotOptimize(out.data.data());
    ++solves;
    // Success = the solver's own convergence (E_NOERROR). Its accuracy is reported apart:
    // LMA weights rotation by 0.01 by default, so it stops at ~1e-4 rad.
    if (rc == KDL::ChainIkSolverPos_LMA::E_NOERROR) {
      ++converged;
      KDL::Frame F;
      fk.JntToCart(out, F);
      const double dp = (F.p - targets[i].p).Norm();
      const double dr = KDL::diff(F.M, targets[i].M).Norm();
      max_dp = std::max(max_dp, dp);
      max_dr = std::max(max_dr, dr);
      accurate += dp <= 1e-4 && dr <= 1e-3;
      ArmQ q;
      for (int j = 0; j < 6; ++j) q[j] = out(j);
      in_limits += arm.WithinLimits(q);
    }
    i = (i + 1) % targets.size();
  }
  state.counters["accurate_rate"] = static_cast<double>(accurate) / std::max(1L, solves);
  state.counters["max_dp_m"] = max_dp;
  state.counters["max_dr_rad"] = max_dr;
  state.counters["success_rate"] = static_cast<double>(converged) / std::max(1L, solves);
  state.counters["within_limits_rate"] = static_cast<double>(in_limits) / std::max(1L, solves);
}
// Each iteration is one solve over the cycled pose set; enough iterations to cover all 10 000.
// Three rounds, each KDL then the analytic solver (all solutions, the headline; and without the
// 2 pi variants), so that every ratio is measured side by side.
constexpr int kRounds = 3;
void RegisterSideBySide() {
  for (int r = 1; r <= kRounds; ++r) {
    const std::string tag = "/round:" + std::to_string(r);
    benchmark::RegisterBenchmark(("BM_KdlLmaIk" + tag).c_str(), BM_KdlLmaIk)->Iterations(kNumPoses);
    // The analytic solver takes ~1 us: ten passes over the same 10 000 poses (the time per
    // solve is averaged over 100 000 solves, less exposed to a preemption).
    benchmark::RegisterBenchmark(("BM_OpwIkAllSolutions_SamePoses" + tag).c_str(), BM_OpwIkAllSolutionsNoCheck)
        ->Iterations(10 * kNumPoses);
    benchmark::RegisterBenchmark(("BM_OpwIkNoVariants_SamePoses" + tag).c_str(), BM_OpwIkNoVariantsNoCheck)
        ->Iterations(10 * kNumPoses);
  }
}
#endif

// Remembers each benchmark's time per iteration and counters, for the summary.
class Recorder : public benchmark::ConsoleReporter {
 public:
  struct Entry {
    double ns = 0;
    double cpu_ns = 0;
    std::map<std::string, double> counters;
  };
  std::map<std::string, Entry> entries;
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& r : runs) {
      Entry e;
      e.ns = r.GetAdjustedRealTime();
      e.cpu_ns = r.GetAdjustedCPUTime();
      for (const auto& [k, v] : r.counters) e.counters[k] = v.value;
      entries[r.benchmark_name()] = e;
    }
    ConsoleReporter::ReportRuns(runs);
  }
};

}  // namespace

int main(int argc, char** argv) {
#ifdef REBARCELL_HAVE_KDL
  RegisterSideBySide();
#endif
  benchmark::Initialize(&argc, argv);
  Recorder rec;
#ifdef REBARCELL_HAVE_KDL
  {
    // Sanity check of the KDL chain: its FK against ours on the first 100 poses.
    const KDL::Chain chain = BuildChain();
    KDL::ChainFkSolverPos_recursive fk(chain);
    double worst = 0;
    for (int i = 0; i < 100; ++i) {
      KDL::JntArray q(6);
      for (int j = 0; j < 6; ++j) q(j) = Poses().q[i][j];
      KDL::Frame F;
      fk.JntToCart(q, F);
      const KDL::Frame T = ToKdl(Poses().X[i]);
      worst = std::max({worst, (F.p - T.p).Norm(), KDL::diff(F.M, T.M).Norm()});
    }
    std::printf("KDL chain FK vs OPW FK, max difference over 100 poses: %.3g\n", worst);
    KDL::ChainIkSolverPos_LMA solver(chain, 1e-5, 500, 1e-15);
    KDL::JntArray seed(6), out(6);
    const ArmQ s = NominalSeed();
    for (int j = 0; j < 6; ++j) seed(j) = s[j];
    const int rc = solver.CartToJnt(seed, ToKdl(Poses().X[0]), out);
    std::printf("KDL LMA pose 0: rc %d, iterations %d, last |dp| %.3g, |dr| %.3g\n", rc,
                solver.lastNrOfIter, solver.lastDifference, solver.lastRotDiff);
  }
#endif
  benchmark::RunSpecifiedBenchmarks(&rec);
  auto find = [&](const std::string& prefix) -> const Recorder::Entry* {
    for (const auto& [name, e] : rec.entries) {
      if (name.rfind(prefix, 0) == 0) return &e;
    }
    return nullptr;
  };
  std::printf("\nSummary (%d reachable poses from seeded random in-limit configurations, seed %llu):\n",
              kNumPoses, static_cast<unsigned long long>(kSeed));
  const auto* opw = find("BM_OpwIkAllSolutionsNoCheck");
  const auto* novar = find("BM_OpwIkNoVariantsNoCheck");
  const auto* opw_checked = find("BM_OpwIkAllSolutions/");
  if (!opw_checked) opw_checked = find("BM_OpwIkAllSolutions");
  if (opw) {
    std::printf("  analytic IK, all solutions: %.3f us per solve (CPU %.3f us)\n", opw->ns / 1000.0,
                opw->cpu_ns / 1000.0);
  }
  if (novar) {
    std::printf("  analytic IK, base solutions only (no 2 pi variants, %.2f per pose): %.3f us per solve (CPU %.3f us)\n",
                novar->counters.at("solutions_per_pose"), novar->ns / 1000.0, novar->cpu_ns / 1000.0);
  }
  if (opw_checked && opw_checked->counters.count("success_rate")) {
    std::printf("  analytic IK success rate: %.4f (solutions per pose %.2f)\n",
                opw_checked->counters.at("success_rate"),
                opw_checked->counters.at("solutions_per_pose"));
  }
#ifdef REBARCELL_HAVE_KDL
  const auto* kdl = find("BM_KdlLmaIk/round:1");
  if (kdl) {
    std::printf("  KDL ChainIkSolverPos_LMA (one solution): %.3f us per solve, success (converged) "
                "rate %.4f, within 1e-4 m and 1e-3 rad %.4f, converged and within joint limits "
                "%.4f, worst converged error %.3g m / %.3g rad\n",
                kdl->ns / 1000.0, kdl->counters.at("success_rate"),
                kdl->counters.at("accurate_rate"), kdl->counters.at("within_limits_rate"),
                kdl->counters.at("max_dp_m"), kdl->counters.at("max_dr_rad"));
  }
  // Per round: KDL and the analytic solver back to back on the same poses.
  std::vector<double> wall, cpu, wall_nv, cpu_nv;
  for (int r = 1; r <= kRounds; ++r) {
    const std::string tag = "/round:" + std::to_string(r);
    const auto* k = find("BM_KdlLmaIk" + tag);
    const auto* a = find("BM_OpwIkAllSolutions_SamePoses" + tag);
    const auto* b = find("BM_OpwIkNoVariants_SamePoses" + tag);
    if (!k || !a || !b) continue;
    wall.push_back(k->ns / a->ns);
    cpu.push_back(k->cpu_ns / a->cpu_ns);
    wall_nv.push_back(k->ns / b->ns);
    cpu_nv.push_back(k->cpu_ns / b->cpu_ns);
    std::printf("  round %d: KDL %.2f us (CPU %.2f), analytic all solutions %.3f us (CPU %.3f), without 2 pi "
                "variants %.3f us (CPU %.3f)\n",
                r, k->ns / 1000.0, k->cpu_ns / 1000.0, a->ns / 1000.0, a->cpu_ns / 1000.0, b->ns / 1000.0,
                b->cpu_ns / 1000.0);
  }
  auto median = [](std::vector<double> v) {
    if (v.empty()) return 0.0;
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
  };
  if (!wall.empty()) {
    std::printf("  HEADLINE ratio KDL / analytic IK with all solutions (same 10 000 poses, side by side, median of "
                "%zu rounds): %.1fx wall, %.1fx CPU\n",
                wall.size(), median(wall), median(cpu));
    std::printf("  (not like with like: KDL / analytic IK without the 2 pi variants: %.1fx wall, %.1fx CPU)\n",
                median(wall_nv), median(cpu_nv));
  }
#else
  std::printf("  KDL not found at build time: no comparison\n");
#endif
  benchmark::Shutdown();
  return 0;
}
