#include "core/planning/path_reuse.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>

namespace rebarcell::planning {

namespace {

using geometry::RigidTransform;

constexpr double kSameM = 1e-6;    // positions equal within 1 µm
constexpr double kSameRot = 1e-6;  // rotation matrix entries equal within 1e-6 (≈ 1 µrad)
constexpr double kHomeTol = 1e-9;
constexpr double kSpliceBandM = 0.001;

bool SameRotation(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return (a - b).cwiseAbs().maxCoeff() <= kSameRot;
}

bool SameTransform(const RigidTransform& a, const RigidTransform& b) {
  return (a.translation() - b.translation()).norm() <= kSameM && SameRotation(a.rotation(), b.rotation());
}

const model::TieInstruction* InstructionOf(const model::SupplementaryData& s, model::RebarId bar) {
  const model::TieInstruction* out = nullptr;
  for (const auto& ti : s.tie_instructions) {
    if (ti.bar == bar) out = &ti;  // the last one wins, as in MakeBarTask
  }
  return out;
}

const model::TiePoint* FindTie(const model::SupplementaryData& s, model::TieId id) {
  for (const model::TiePoint& t : s.ties) {
    if (t.id == id) return &t;
  }
  return nullptr;
}

// (position in the tie order, robot) of each release, sorted.
std::vector<std::pair<long, int>> ReleaseKeys(const model::TieInstruction& in) {
  std::vector<std::pair<long, int>> out;
  for (const model::Release& r : in.releases) {
    const auto it = std::find(in.tie_order.begin(), in.tie_order.end(), r.before_tie);
    out.push_back({static_cast<long>(it - in.tie_order.begin()), r.robot});
  }
  std::sort(out.begin(), out.end());
  return out;
}

bool SameGeometry(const model::Rebar& a, const model::Rebar& b) {
  if (a.shape != b.shape || std::abs(a.diameter_m - b.diameter_m) > 1e-9) return false;
  if (!SameRotation(a.X_CageRebar.rotation(), b.X_CageRebar.rotation())) return false;
  const auto& va = a.centerline_Rebar.vertices;
  const auto& vb = b.centerline_Rebar.vertices;
  const auto& ra = a.centerline_Rebar.bend_radius_m;
  const auto& rb = b.centerline_Rebar.bend_radius_m;
  if (va.size() != vb.size() || ra.size() != rb.size()) return false;
  for (std::size_t i = 0; i < va.size(); ++i) {
    if ((va[i] - vb[i]).norm() > kSameM) return false;
  }
  for (std::size_t i = 0; i < ra.size(); ++i) {
    if (std::abs(ra[i] - rb[i]) > kSameM) return false;
  }
  return true;
}

// The cell state of `w` with each robot in `shifted` moved by t (gantry only) and, when
// `shift_bar`, the bar moved by t.
Waypoint Shifted(const Waypoint& w, const Eigen::Vector3d& t, const bool shifted[kNumRobots], bool shift_bar) {
  Waypoint out = w;
  for (int r = 0; r < kNumRobots; ++r) {
    if (shifted[r]) out.q.segment<3>(RobotOffset(r)) += t;
  }
  if (shift_bar) out.X_CellBar = RigidTransform(w.X_CellBar.rotation(), w.X_CellBar.translation() + t);
  return out;
}

bool RobotMoves(const Segment& s, int r) {
  const int o = RobotOffset(r);
  for (const Waypoint& w : s.waypoints) {
    if ((w.q.segment<kRobotDof>(o) - s.waypoints.front().q.segment<kRobotDof>(o)).cwiseAbs().maxCoeff() > 1e-12) {
      return true;
    }
  }
  return false;
}

bool BarStatic(const Segment& s) {
  for (const Waypoint& w : s.waypoints) {
    if (!w.X_CellBar.IsNearlyEqualTo(s.waypoints.front().X_CellBar, 1e-12, 1e-12)) return false;
  }
  return true;
}

// Dense steps (excluding `from`, including the goal) of a linear joint-space move.
std::vector<Waypoint> JointSteps(const Waypoint& from, const CellQ& q_goal, const InterpolationParams& p) {
  const CellQ d = q_goal - from.q;
  double steps = 1.0;
  for (int r = 0; r < kNumRobots; ++r) {
    const int o = RobotOffset(r);
    steps = std::max(steps, d.segment<3>(o).cwiseAbs().maxCoeff() / p.max_step_m);
    steps = std::max(steps, d.segment<6>(o + 3).cwiseAbs().maxCoeff() / p.max_step_rad);
  }
  const int n = static_cast<int>(std::ceil(steps - 1e-9));
  std::vector<Waypoint> out;
  for (int s = 1; s <= n; ++s) {
    Waypoint w = from;
    w.q = s == n ? q_goal : CellQ(from.q + d * (static_cast<double>(s) / n));
    out.push_back(w);
  }
  return out;
}

// How the robots get back from their shifted homes.
enum class HomeMode {
  kAllAtEnd,    // the whole plan shifted; at the end all three gantries move back by −t together
  kGantryBack,  // each robot's gantry moves back by −t where its shifted move home ends (when
                // within limits; else as kJointHome)
  kJointHome,   // each move home is a linear joint-space move from the shifted path
};

// One candidate. `used_gantry_back`: a kGantryBack candidate moved some gantry back.
std::optional<ReuseCandidate> Build(const kinematics::CellModel& cell, const model::Rebar& bar_original,
                                    const BarPlan& original, const TwinOffset& offset,
                                    const Eigen::Vector3d& t, const InterpolationParams& p,
                                    HomeMode mode, bool* used_gantry_back) {
  *used_gantry_back = false;
  const bool joint_homes = mode == HomeMode::kJointHome;
  const CellQ home = cell.home();
  std::map<std::int64_t, model::TieId> tie_map;
  for (const auto& [a, b] : offset.ties) tie_map[a.value()] = b;

  const auto transport = std::find_if(original.segments.begin(), original.segments.end(),
                                      [](const Segment& s) { return s.kind == SegmentKind::kTransport; });
  if (transport == original.segments.end() || transport->waypoints.empty()) return std::nullopt;
  const std::size_t ti = static_cast<std::size_t>(transport - original.segments.begin());

  // The splice: the last transport waypoint whose bar (its centroid) is within 1 mm of its
  // highest, where the carry over the cage ends and the descent into its place begins.
  const std::vector<Eigen::Vector3d> pts = bar_original.SampledCenterline_Rebar().points;
  Eigen::Vector3d centroid_Bar = Eigen::Vector3d::Zero();
  for (const auto& pt : pts) centroid_Bar += pt;
  centroid_Bar /= static_cast<double>(std::max<std::size_t>(1, pts.size()));
  double top = -1e300;
  for (const Waypoint& w : transport->waypoints) top = std::max(top, (w.X_CellBar * centroid_Bar).z());
  std::size_t k = 0;
  for (std::size_t i = 0; i < transport->waypoints.size(); ++i) {
    if ((transport->waypoints[i].X_CellBar * centroid_Bar).z() >= top - kSpliceBandM) k = i;
  }

  BarPlan plan;
  plan.bar = offset.twin;
  plan.seed = original.seed;
  plan.status = PlanStatus::kSuccess;
  for (std::size_t i = 0; i < ti; ++i) plan.segments.push_back(original.segments[i]);

  bool shifted[kNumRobots] = {true, true, true};
  {
    Segment s = *transport;
    s.waypoints.assign(transport->waypoints.begin(), transport->waypoints.begin() + static_cast<long>(k) + 1);
    // The gantries carry the bar by t, arms still.
    const Waypoint at = transport->waypoints[k];
    const int n = std::max(1, static_cast<int>(std::ceil(t.norm() / p.max_step_m - 1e-9)));
    for (int j = 1; j <= n; ++j) {
      const double f = static_cast<double>(j) / n;
      Waypoint w = Shifted(at, f * t, shifted, true);
      s.waypoints.push_back(w);
    }
    for (std::size_t i = k + 1; i < transport->waypoints.size(); ++i) {
      s.waypoints.push_back(Shifted(transport->waypoints[i], t, shifted, true));
    }
    plan.segments.push_back(std::move(s));
  }
  for (std::size_t si = ti + 1; si < original.segments.size(); ++si) {
    const Segment& o = original.segments[si];
    if (o.waypoints.empty()) return std::nullopt;
    Segment s = o;
    if (s.tie) {
      const auto m = tie_map.find(s.tie->value());
      if (m == tie_map.end()) return std::nullopt;  // a tie the twin has no counterpart of
      s.tie = m->second;
    }
    s.waypoints.clear();
    for (const Waypoint& w : o.waypoints) s.waypoints.push_back(Shifted(w, t, shifted, true));
    // A move home of a shifted robot: it, and every shifted robot moving with it (the waiting
    // tying robot follows the placing robots), get back to their unshifted end.
    std::vector<int> homing;
    bool goes_home = false;
    for (int r = 0; r < kNumRobots; ++r) {
      const RobotQ end = GetRobotQ(o.waypoints.back().q, r);
      if (shifted[r] && RobotMoves(o, r)) {
        homing.push_back(r);
        goes_home = goes_home || (end - GetRobotQ(home, r)).cwiseAbs().maxCoeff() <= kHomeTol;
      }
    }
    if (!goes_home || mode == HomeMode::kAllAtEnd) homing.clear();
    if (!homing.empty()) {
      CellQ q_end = s.waypoints.back().q;
      for (int r : homing) SetRobotQ(q_end, r, GetRobotQ(o.waypoints.back().q, r));  // exactly
      bool gantry_back = !joint_homes;
      std::vector<Waypoint> back;
      if (gantry_back) {
        // After the shifted path, the homing robots' gantries move back by −t.
        const int n = std::max(1, static_cast<int>(std::ceil(t.norm() / p.max_step_m - 1e-9)));
        for (int j = 1; j <= n; ++j) {
          Waypoint w = s.waypoints.back();
          if (j == n) {
            w.q = q_end;
          } else {
            for (int r : homing) w.q.segment<3>(RobotOffset(r)) -= (static_cast<double>(j) / n) * t;
          }
          if (!cell.IsValidState(w.q)) {
            gantry_back = false;
            break;
          }
          back.push_back(w);
        }
      }
      if (gantry_back) {
        *used_gantry_back = true;
        s.waypoints.insert(s.waypoints.end(), back.begin(), back.end());
      } else {
        if (!BarStatic(o)) return std::nullopt;
        const Waypoint start = s.waypoints.front();
        s.waypoints = {start};
        for (Waypoint& w : JointSteps(start, q_end, p)) s.waypoints.push_back(std::move(w));
        s.motion = MotionKind::kJoint;
      }
      for (int r : homing) shifted[r] = false;
    }
    plan.segments.push_back(std::move(s));
  }
  if (mode == HomeMode::kAllAtEnd) {
    // All three gantries back by −t together (the gantry order is kept), arms at home.
    const Waypoint last = plan.segments.back().waypoints.back();
    if ((last.q - Shifted(Waypoint{home, last.X_CellBar}, t, shifted, false).q).cwiseAbs().maxCoeff() > kHomeTol) {
      return std::nullopt;  // the original does not end at home
    }
    Segment back;
    back.kind = SegmentKind::kHome;
    back.motion = MotionKind::kJoint;
    back.bar_in_place = plan.segments.back().bar_in_place;
    back.waypoints = {last};
    CellQ goal = home;
    for (Waypoint& w : JointSteps(last, goal, p)) back.waypoints.push_back(std::move(w));
    plan.segments.push_back(std::move(back));
  }
  const CellQ& q_last = plan.segments.back().waypoints.back().q;
  if ((q_last - home).cwiseAbs().maxCoeff() > kHomeTol) return std::nullopt;  // a robot stays shifted

  char msg[256];
  std::snprintf(msg, sizeof msg, "reused: the plan of bar #%lld offset by (%.4f, %.4f, %.4f) m through the gantry axes",
                static_cast<long long>(offset.original.value()), t.x(), t.y(), t.z());
  plan.message = msg;
  ReuseCandidate c;
  c.plan = std::move(plan);
  c.how = mode == HomeMode::kAllAtEnd     ? "shifted, all gantries back by -t at the end"
          : mode == HomeMode::kGantryBack ? "shifted, each gantry back by -t after its move home"
                                          : "shifted, each robot home in joint space";
  return c;
}

}  // namespace

std::optional<TwinOffset> FindTwinOffset(const model::Cage& cage, model::RebarId original,
                                         model::RebarId twin) {
  if (original == twin || !cage.supplementary) return std::nullopt;
  const model::Rebar* a = cage.FindBar(original);
  const model::Rebar* b = cage.FindBar(twin);
  if (a == nullptr || b == nullptr || !SameGeometry(*a, *b)) return std::nullopt;
  TwinOffset out;
  out.original = original;
  out.twin = twin;
  out.t_Cage = b->X_CageRebar.translation() - a->X_CageRebar.translation();
  const model::SupplementaryData& s = *cage.supplementary;

  // Grips: the same robots at the same places on the bar.
  std::vector<const model::GripPoint*> ga, gb;
  for (const model::GripPoint& g : s.grips) {
    if (g.bar == original) ga.push_back(&g);
    if (g.bar == twin) gb.push_back(&g);
  }
  if (ga.size() != gb.size() || ga.empty()) return std::nullopt;
  for (const model::GripPoint* g : ga) {
    const int same_robot = static_cast<int>(std::count_if(gb.begin(), gb.end(), [&](const auto* h) { return h->robot == g->robot; }));
    const int mine = static_cast<int>(std::count_if(ga.begin(), ga.end(), [&](const auto* h) { return h->robot == g->robot; }));
    if (same_robot != 1 || mine != 1) return std::nullopt;
    const auto h = std::find_if(gb.begin(), gb.end(), [&](const auto* x) { return x->robot == g->robot; });
    if (!SameTransform(g->X_RebarGrip, (*h)->X_RebarGrip)) return std::nullopt;
  }

  // Ties and releases.
  const model::TieInstruction* ia = InstructionOf(s, original);
  const model::TieInstruction* ib = InstructionOf(s, twin);
  const std::size_t na = ia ? ia->tie_order.size() : 0, nb = ib ? ib->tie_order.size() : 0;
  if (na != nb) return std::nullopt;
  for (std::size_t k = 0; k < na; ++k) {
    const model::TiePoint* ta = FindTie(s, ia->tie_order[k]);
    const model::TiePoint* tb = FindTie(s, ib->tie_order[k]);
    if (ta == nullptr || tb == nullptr) return std::nullopt;
    if ((ta->bar_a == original) != (tb->bar_a == twin) || (ta->bar_b == original) != (tb->bar_b == twin)) {
      return std::nullopt;
    }
    if ((tb->X_CageTie.translation() - ta->X_CageTie.translation() - out.t_Cage).norm() > kSameM ||
        !SameRotation(ta->X_CageTie.rotation(), tb->X_CageTie.rotation())) {
      return std::nullopt;
    }
    out.ties.push_back({ta->id, tb->id});
  }
  if (na > 0) {
    if (ReleaseKeys(*ia) != ReleaseKeys(*ib)) return std::nullopt;
  } else if ((ia && !ia->releases.empty()) || (ib && !ib->releases.empty())) {
    return std::nullopt;
  }
  return out;
}

std::vector<std::size_t> TwinRepresentatives(const model::Cage& cage,
                                             const std::vector<model::RebarId>& order) {
  std::vector<std::size_t> rep(order.size());
  std::vector<std::size_t> reps;
  for (std::size_t i = 0; i < order.size(); ++i) {
    rep[i] = i;
    for (std::size_t j : reps) {
      if (FindTwinOffset(cage, order[j], order[i])) {
        rep[i] = j;
        break;
      }
    }
    if (rep[i] == i) reps.push_back(i);
  }
  return rep;
}

std::vector<ReuseCandidate> OffsetPlanCandidates(const kinematics::CellModel& cell,
                                                 const geometry::RigidTransform& X_CellCage,
                                                 const model::Cage& cage, const BarPlan& original,
                                                 const TwinOffset& offset,
                                                 const InterpolationParams& params) {
  std::vector<ReuseCandidate> out;
  const model::Rebar* bar = cage.FindBar(offset.original);
  if (!original.ok() || original.bar != offset.original || bar == nullptr) return out;
  const Eigen::Vector3d t = X_CellCage.rotation() * offset.t_Cage;
  bool gantry_back = false, dummy = false;
  if (auto c = Build(cell, *bar, original, offset, t, params, HomeMode::kAllAtEnd, &dummy)) out.push_back(std::move(*c));
  const std::size_t before = out.size();
  if (auto c = Build(cell, *bar, original, offset, t, params, HomeMode::kGantryBack, &gantry_back)) out.push_back(std::move(*c));
  // The joint-space variant differs from the previous only where that moved a gantry back.
  if (out.size() == before || gantry_back) {
    if (auto c = Build(cell, *bar, original, offset, t, params, HomeMode::kJointHome, &dummy)) out.push_back(std::move(*c));
  }
  return out;
}

}  // namespace rebarcell::planning
