// Collision benchmarks: validity of one full 27-DOF placing state (two robots gripping the held
// bar at its place, the tying robot at its safe position) against rc1 ... rc6, broadphase vs
// brute force; bar-to-neighbour distances in rc6. See bench/collision.md.

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>

#include "core/collision/cell_geometry.h"
#include "core/collision/collision_queries.h"
#include "core/formats/cell_json.h"
#include "core/geometry/random_generator.h"
#include "core/kinematics/opw_ik.h"
#include "core/model/reference_cages.h"

namespace rc = rebarcell;
using rc::collision::CheckerKind;
using rc::collision::CollisionWorld;
using rc::collision::QueryContext;
using rc::collision::StateQuery;
using rc::kinematics::CellQ;

namespace {

const rc::kinematics::CellModel& Cell() {
  static const rc::kinematics::CellModel cell =
      rc::formats::LoadCellModel(std::string(REBARCELL_SOURCE_DIR) + "/cells/default.json");
  return cell;
}

struct Scenario {
  std::string cage_name;
  std::unique_ptr<CollisionWorld> world;
  CellQ q;
  StateQuery query;
  std::string what;
};

// A placing state: bar b held at its place; robots 1 and 3 grip it at f0 and 1 - f0 of its
// length with the tool pointing down; the gantry is searched on a small grid above each grip,
// the arm by analytic IK; robot 2 at its safe position. Returns false when no valid combination
// is found for this bar.
bool TryPlacing(const CollisionWorld& w, QueryContext& ctx, const rc::model::Rebar& bar, int b, double f0,
                Scenario* out) {
  const rc::kinematics::CellModel& cell = Cell();
  const rc::geometry::SampledCurve c = bar.SampledCenterline_Rebar();
  const rc::geometry::RigidTransform& X_CellRebar = w.X_CellRebar(b);
  std::vector<rc::geometry::RigidTransform> grips;
  for (const double f : {f0, 1.0 - f0}) {
    const Eigen::Vector3d p = X_CellRebar * c.PointAt(f * c.length());
    Eigen::Vector3d x = X_CellRebar.rotation() * c.TangentAt(f * c.length());
    x.z() = 0.0;
    if (x.norm() < 0.5) return false;  // not a horizontal stretch
    x.normalize();
    const Eigen::Vector3d z(0, 0, -1);
    Eigen::Matrix3d R;
    R.col(0) = x;
    R.col(1) = z.cross(x);
    R.col(2) = z;
    grips.emplace_back(R, p);
  }
  if (grips[0].translation().x() > grips[1].translation().x()) std::swap(grips[0], grips[1]);
  const int robots[2] = {0, 2};
  std::vector<rc::kinematics::RobotQ> candidates[2];
  for (int k = 0; k < 2; ++k) {
    const int r = robots[k];
    const auto& rd = cell.robot(r);
    const rc::geometry::RigidTransform X_CellTool0 = grips[k] * rd.tool.X_Tool0Tcp.inverse();
    for (const double dz : {0.75, 0.85, 0.95, 1.05}) {
      for (const double dy : {0.0, -0.2, 0.2, -0.35, 0.35}) {
        for (const double dx : {0.0, -0.25, 0.25}) {
          Eigen::Vector3d g = grips[k].translation() + Eigen::Vector3d(dx, dy, dz);
          bool in = true;
          for (int a = 0; a < 3; ++a) {
            in = in && g[a] >= rd.gantry.axes[a].lower && g[a] <= rd.gantry.axes[a].upper;
          }
          if (!in) continue;
          const auto ik = rc::kinematics::SolveOpwIk(cell.opw_arm(r), cell.X_CellBase(r, g).inverse() * X_CellTool0,
                                                     rc::kinematics::ArmQ::Zero());
          for (const auto& s : ik.solutions) {
            rc::kinematics::RobotQ q;
            q << g, s;
            candidates[k].push_back(q);
            if (candidates[k].size() >= 40) break;
          }
        }
      }
    }
  }
  for (const auto& q0 : candidates[0]) {
    for (const auto& q2 : candidates[1]) {
      CellQ q = cell.home();
      rc::kinematics::CellModel::SetRobotJoints(q, 0, q0);
      rc::kinematics::CellModel::SetRobotJoints(q, 2, q2);
      q = cell.WithSafePosition(q, 1);
      if (!cell.IsValidState(q)) continue;
      StateQuery query{w.AllBars(), rc::collision::HeldBar::InCell(bar.id, X_CellRebar, {0, 2}), {}};
      if (rc::collision::IsStateValid(w, ctx, q, query)) {
        out->q = q;
        out->query = query;
        out->what = "placing " + w.bar_label(b);
        return true;
      }
    }
  }
  return false;
}

Scenario MakeScenario(const std::string& name) {
  Scenario s;
  s.cage_name = name;
  const rc::model::Cage cage = rc::model::GenerateReferenceCage(name);
  s.world = std::make_unique<CollisionWorld>(rc::collision::BuildCollisionWorld(Cell(), cage));
  QueryContext ctx(*s.world);
  // Longest bars first.
  std::vector<int> order(cage.bars.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return cage.bars[a].length_m() > cage.bars[b].length_m(); });
  for (const int b : order) {
    for (const double f0 : {0.25, 0.23, 0.27, 0.21, 0.29}) {
      if (TryPlacing(*s.world, ctx, cage.bars[b], s.world->bar_index(cage.bars[b].id), f0, &s)) return s;
    }
  }
  // Fallback: home with the longest bar held in its place.
  const int b = s.world->bar_index(cage.bars[order[0]].id);
  s.q = Cell().home();
  s.query = StateQuery{s.world->AllBars(), rc::collision::HeldBar::InCell(cage.bars[order[0]].id, s.world->X_CellRebar(b), {0, 2}), {}};
  s.what = "home, " + s.world->bar_label(b) + " held in place (no placing state found)";
  return s;
}

Scenario& GetScenario(const std::string& name) {
  static std::map<std::string, Scenario> cache;
  auto it = cache.find(name);
  if (it == cache.end()) it = cache.emplace(name, MakeScenario(name)).first;
  return it->second;
}

const char* kCages[] = {"rc1", "rc2", "rc3", "rc4", "rc5", "rc6"};

void BM_StateValidity(benchmark::State& state, const char* cage, CheckerKind kind) {
  Scenario& s = GetScenario(cage);
  QueryContext ctx(*s.world, kind);
  bool valid = true;
  for (auto _ : state) {
    valid = rc::collision::IsStateValid(*s.world, ctx, s.q, s.query) && valid;
    benchmark::DoNotOptimize(valid);
  }
  state.counters["bars"] = s.world->num_bars();
  state.counters["capsules"] = s.world->num_bar_capsules();
  state.counters["valid"] = valid ? 1 : 0;
}

void BM_BarNeighbours(benchmark::State& state, CheckerKind kind) {
  Scenario& s = GetScenario("rc6");
  const CollisionWorld& w = *s.world;
  QueryContext ctx(w, kind);
  const rc::collision::BarMask all = w.AllBars();
  int b = 0;
  std::size_t neighbours = 0;
  for (auto _ : state) {
    const auto d = rc::collision::BarNeighbourDistances(w, ctx, w.bar_id(b), w.X_CellRebar(b), all, 0.01);
    neighbours += d.size();
    b = (b + 1) % w.num_bars();
  }
  state.counters["neighbours_per_query"] = static_cast<double>(neighbours) / static_cast<double>(state.iterations());
}

// Median of single-call times (ns), measured with steady_clock over `n` calls.
template <typename F>
double MedianNs(int n, F f) {
  std::vector<double> t(n);
  for (int i = 0; i < n; ++i) {
    const auto a = std::chrono::steady_clock::now();
    f(i);
    const auto b = std::chrono::steady_clock::now();
    t[i] = std::chrono::duration<double, std::nano>(b - a).count();
  }
  std::nth_element(t.begin(), t.begin() + n / 2, t.end());
  return t[n / 2];
}

void PrintSummary() {
  std::printf("\nSummary (median of single calls, steady_clock, same run):\n\n");
  std::printf("| cage | bars | bar capsules | state | valid | broadphase us | brute force us | brute/broad |\n");
  std::printf("|---|---|---|---|---|---|---|---|\n");
  for (const char* name : kCages) {
    Scenario& s = GetScenario(name);
    QueryContext fast(*s.world, CheckerKind::kBroadphase);
    QueryContext brute(*s.world, CheckerKind::kBruteForce);
    const bool valid = rc::collision::IsStateValid(*s.world, fast, s.q, s.query);
    const double tf = MedianNs(4001, [&](int) { benchmark::DoNotOptimize(rc::collision::IsStateValid(*s.world, fast, s.q, s.query)); });
    const double tb = MedianNs(201, [&](int) { benchmark::DoNotOptimize(rc::collision::IsStateValid(*s.world, brute, s.q, s.query)); });
    std::printf("| %s | %d | %d | %s | %s | %.2f | %.1f | %.0f |\n", name, s.world->num_bars(), s.world->num_bar_capsules(),
                s.what.c_str(), valid ? "yes" : "no", tf / 1000.0, tb / 1000.0, tb / tf);
  }
  Scenario& s = GetScenario("rc6");
  const CollisionWorld& w = *s.world;
  QueryContext fast(w, CheckerKind::kBroadphase);
  QueryContext brute(w, CheckerKind::kBruteForce);
  const rc::collision::BarMask all = w.AllBars();
  auto query = [&](QueryContext& ctx, int i) {
    const int b = i % w.num_bars();
    benchmark::DoNotOptimize(rc::collision::BarNeighbourDistances(w, ctx, w.bar_id(b), w.X_CellRebar(b), all, 0.01));
  };
  const double df = MedianNs(20 * w.num_bars() + 1, [&](int i) { query(fast, i); });
  const double db = MedianNs(2 * w.num_bars() + 1, [&](int i) { query(brute, i); });
  std::printf("\nrc6 bar vs its neighbours within 10 mm, every bar at its place: broadphase median %.2f us, "
              "brute force %.1f us, ratio %.0f\n", df / 1000.0, db / 1000.0, db / df);
  // Random states of the whole cell (mixed valid / invalid, first collision stops the check).
  rc::geometry::RandomGenerator rng(1);
  std::vector<CellQ> qs;
  for (int i = 0; i < 512; ++i) {
    CellQ q = Cell().home();
    for (int j = 0; j < rc::kinematics::kCellDof; ++j) {
      const auto& l = Cell().joint_limits()[j];
      q[j] = rng.Uniform(l.lower, l.upper);
    }
    q[0] = rng.Uniform(0.0, 1.5);
    q[9] = rng.Uniform(2.05, 3.55);
    q[18] = rng.Uniform(4.1, 5.6);
    qs.push_back(q);
  }
  const StateQuery none{all, {}, {}};
  int invalid = 0;
  for (const auto& q : qs) invalid += rc::collision::IsStateValid(w, fast, q, none) ? 0 : 1;
  const double rf = MedianNs(4096, [&](int i) { benchmark::DoNotOptimize(rc::collision::IsStateValid(w, fast, qs[i % 512], none)); });
  std::printf("rc6 random cell states (%d of 512 invalid, stop at the first collision): broadphase median %.2f us\n",
              invalid, rf / 1000.0);
}

}  // namespace

int main(int argc, char** argv) {
  for (const char* name : kCages) {
    benchmark::RegisterBenchmark((std::string("StateValidity/broadphase/") + name).c_str(), BM_StateValidity, name,
                                 CheckerKind::kBroadphase)
        ->Unit(benchmark::kMicrosecond);
  }
  benchmark::RegisterBenchmark("StateValidity/brute_force/rc6", BM_StateValidity, "rc6", CheckerKind::kBruteForce)
      ->Unit(benchmark::kMicrosecond);
  benchmark::RegisterBenchmark("BarNeighbours/broadphase/rc6", BM_BarNeighbours, CheckerKind::kBroadphase)
      ->Unit(benchmark::kMicrosecond);
  benchmark::RegisterBenchmark("BarNeighbours/brute_force/rc6", BM_BarNeighbours, CheckerKind::kBruteForce)
      ->Unit(benchmark::kMicrosecond);
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  PrintSummary();
  return 0;
}
