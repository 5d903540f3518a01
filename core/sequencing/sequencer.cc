#include "core/sequencing/sequencer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <map>
#include <set>
#include <sstream>

#include <Eigen/Geometry>

#include "core/collision/collision_queries.h"
#include "core/collision/query_context.h"
#include "core/geometry/point_spread.h"
#include "core/geometry/random_generator.h"
#include "core/geometry/segment_distance.h"
#include "core/kinematics/sampling.h"
#include "core/model/crossings.h"
#include "core/planning/gantry_sampling.h"
#include "core/planning/rebar_path.h"

namespace rebarcell::sequencing {

namespace col = collision;
namespace kin = kinematics;
using Eigen::Vector3d;
using geometry::RigidTransform;
using model::RebarId;
using model::TieId;

const char* ToString(InfeasibilityKind kind) {
  switch (kind) {
    case InfeasibilityKind::kNotBarByBar: return "not_bar_by_bar";
    case InfeasibilityKind::kInvalidSequence: return "invalid_sequence";
    case InfeasibilityKind::kUnsupported: return "unsupported";
    case InfeasibilityKind::kExtractionBlocked: return "extraction_blocked";
    case InfeasibilityKind::kNoPlaceConfiguration: return "no_place_configuration";
    case InfeasibilityKind::kNoTieConfiguration: return "no_tie_configuration";
    case InfeasibilityKind::kTooFewTies: return "too_few_ties";
    case InfeasibilityKind::kEnclosedBar: return "enclosed_bar";
    case InfeasibilityKind::kBudgetExhausted: return "budget_exhausted";
    case InfeasibilityKind::kCancelled: return "cancelled";
  }
  return "?";
}

bool IsCellReachProblem(InfeasibilityKind kind) {
  return kind == InfeasibilityKind::kNoPlaceConfiguration || kind == InfeasibilityKind::kNoTieConfiguration;
}

bool SequenceResult::ok() const {
  if (sequence.installation_order.empty()) return false;
  return std::all_of(infeasible.begin(), infeasible.end(),
                     [](const Infeasibility& f) { return IsCellReachProblem(f.kind); });
}

namespace {

double TotalTurning(const geometry::SampledCurve& c) {
  double total = 0.0;
  for (std::size_t i = 1; i + 1 < c.points.size(); ++i) {
    const Vector3d a = c.points[i] - c.points[i - 1], b = c.points[i + 1] - c.points[i];
    if (a.norm() < 1e-12 || b.norm() < 1e-12) continue;
    total += std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0));
  }
  return total;
}

}  // namespace

bool IsNotInstallableBarByBar(const model::Rebar& bar) {
  if (bar.shape == model::ShapeKind::kHelix) return true;
  const geometry::SampledCurve c = bar.SampledCenterline_Rebar();
  if (c.points.size() < 3) return false;
  Eigen::AlignedBox3d box;
  for (const Vector3d& p : c.points) box.extend(p);
  const double extent = box.sizes().maxCoeff();
  return TotalTurning(c) > 4.0 * M_PI && c.length() > 4.0 * extent;
}

std::vector<Enclosure> ClosedBarsAround(const model::Cage& cage, int straight) {
  std::vector<Enclosure> out;
  if (straight < 0 || straight >= static_cast<int>(cage.bars.size())) return out;
  const model::Rebar& bar = cage.bars[static_cast<std::size_t>(straight)];
  if (bar.shape != model::ShapeKind::kStraight) return out;
  const std::vector<Vector3d> axis = bar.SampledCenterline_Cage().points;
  if (axis.size() < 2) return out;
  const Vector3d a = axis.front();
  const double len = (axis.back() - a).norm();
  if (len < 1e-9) return out;
  const Vector3d d = (axis.back() - a) / len;
  const Vector3d e1 = d.unitOrthogonal(), e2 = d.cross(e1);
  const double cos_max_tilt = std::cos(25.0 * M_PI / 180.0);
  for (std::size_t i = 0; i < cage.bars.size(); ++i) {
    const model::Rebar& c = cage.bars[i];
    if (c.shape != model::ShapeKind::kClosedLink && c.shape != model::ShapeKind::kHoop) continue;
    const std::vector<Vector3d> pts = c.SampledCenterline_Cage().points;
    if (pts.size() < 3) continue;
    const geometry::PointSpread spread = geometry::SpreadOf(pts);
    const Vector3d& mean = spread.mean;
    const Vector3d n = spread.Smallest();  // the closed bar's normal
    if (std::abs(n.dot(d)) < cos_max_tilt) continue;
    const double t = n.dot(mean - a) / n.dot(d);
    if (t <= 0.0 || t >= len) continue;
    const Vector3d p = a + t * d;
    double turning = 0.0;
    for (std::size_t k = 0; k < pts.size(); ++k) {
      const Vector3d u = pts[k] - p, v = pts[(k + 1) % pts.size()] - p;
      const Eigen::Vector2d qu(u.dot(e1), u.dot(e2)), qv(v.dot(e1), v.dot(e2));
      if (qu.norm() < 1e-12 || qv.norm() < 1e-12) continue;
      turning += std::atan2(qu.x() * qv.y() - qu.y() * qv.x(), qu.dot(qv));
    }
    if (std::abs(turning) > 1.5 * M_PI) out.push_back({static_cast<int>(i), t});
  }
  std::sort(out.begin(), out.end(), [](const Enclosure& x, const Enclosure& y) { return x.s_m < y.s_m; });
  return out;
}

namespace {

constexpr model::RobotIndex kTyingRobot = 1;
constexpr double kNearGripM = 0.10;  // a tie this close to a grip is made after the others

RigidTransform TransZ(double d) { return RigidTransform(Vector3d(0, 0, d)); }

// The box around the capsule of radius `r` on the segment p0-p1, grown by 2 cm more (the
// broadphase of the tool checks against the bars' boxes).
Eigen::AlignedBox3d CapsuleBox(const Vector3d& p0, const Vector3d& p1, double r) {
  Eigen::AlignedBox3d box;
  box.extend(p0);
  box.extend(p1);
  box.min().array() -= r + 0.02;
  box.max().array() += r + 0.02;
  return box;
}

// The polyline `points` with extra points so that consecutive points are at most `step` apart.
std::vector<Vector3d> Densified(const std::vector<Vector3d>& points, double step) {
  std::vector<Vector3d> out;
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (i > 0) {
      const Vector3d d = points[i] - points[i - 1];
      const int n = static_cast<int>(std::ceil(d.norm() / step));
      for (int k = 1; k < n; ++k) out.push_back(points[i - 1] + (static_cast<double>(k) / n) * d);
    }
    out.push_back(points[i]);
  }
  return out;
}

// Geometry of one bar, in the cell.
struct BarGeo {
  const model::Rebar* bar = nullptr;
  int world = -1;  // collision world bar index
  std::vector<Vector3d> points_Bar;
  std::vector<Vector3d> points_Cell;
  double radius = 0.0;
  double low_z = 0.0;   // lowest surface point
  double high_z = 0.0;  // highest surface point
  double mean_z = 0.0;
  Vector3d centre = Vector3d::Zero();
  Eigen::AlignedBox3d box;
  bool rests = false;
  std::string rests_on;
  std::vector<std::size_t> crossings;  // indices into Sequencer::crossings_
  Vector3d thread_axis_Bar = Vector3d::Zero();
};

struct Extraction {
  bool ok = false;
  int blocker = -1;  // cage bar index, -1 when none / structure
  std::string message;
};

// A tie being planned: the crossing, the earlier bar (a) and the bar being installed (b).
struct TieDraft {
  std::size_t crossing = 0;
  int a = -1, b = -1;
  double s_b = 0.0;
  bool patterned = true;
};

class Sequencer {
 public:
  Sequencer(const planning::PlanningScene& scene, const SequencerParams& params,
            const planning::StopToken& stop, SequenceResult& result)
      : scene_(scene), cell_(*scene.cell), world_(*scene.world), cage_(scene.cage), p_(params),
        stop_(stop), out_(result), ctx_(world_), root_rng_(params.seed) {}

  void Generate();
  void Check(const model::SupplementaryData& supplied);

 private:
  void Setup();
  bool HelixCheck();
  // The order's precondition from enclosures alone (EnclosingClosedBars): a straight bar goes in
  // before every closed bar round it, and each bar must be carried when it goes in (rests, or
  // crosses min_ties_per_bar bars before it). Adding bars only adds support, so building up
  // greedily under these two rules finds an order of them whenever one exists; when it gets
  // stuck no installation order exists and the bars are reported (kEnclosedBar) with a jig
  // suggested, before any search. Returns false then.
  bool EnclosureCheck();
  void Fail(InfeasibilityKind kind, std::optional<int> bar, std::optional<TieId> tie,
            const std::string& message) {
    Infeasibility f;
    f.kind = kind;
    if (bar) f.bar = bars_[static_cast<std::size_t>(*bar)].bar->id;
    f.tie = tie;
    f.message = message;
    out_.infeasible.push_back(std::move(f));
  }
  const std::string& Label(int i) const { return labels_[static_cast<std::size_t>(i)]; }

  // Extraction oracle: bar i leaving its place with the bars flagged in `present` in place.
  Extraction Extract(int i, const std::vector<char>& present);
  // Order search (disassembly). Returns the installation order (cage indices) or empty.
  std::vector<int> SearchOrder();
  // Ties of every bar of `order` (drafts, in the order they are made).
  std::vector<std::vector<TieDraft>> DraftTies(const std::vector<int>& order);
  // Open-side approach of a tie made while bars with pos <= pos_b are in place.
  Vector3d ChooseApproach(const TieDraft& d, const std::vector<int>& pos) const;
  // The cell part: place configuration and tie configurations with releases. In generate mode
  // releases are decided; in check mode `supplied_releases` are followed.
  void PlanInstructions(const std::vector<int>& order, const std::vector<std::vector<model::TiePoint>>& ties,
                        std::vector<std::vector<model::GripPoint>>& grips, bool decide_releases,
                        const std::map<std::int64_t, std::vector<model::Release>>& supplied_releases);
  bool PlaceConfiguration(int i, const std::vector<model::GripPoint>& grips,
                          const col::BarMask& present, geometry::RandomGenerator& rng,
                          kin::CellQ& q_place);
  // Straight bars whose grips at 0.22 / 0.78 L cannot be held: other symmetric fractions
  // (0.20 ... 0.35 and 0.15), cleared from crossings the same way. Replaces `grips` on success.
  bool AlternativeGrips(int i, const col::BarMask& present, geometry::RandomGenerator& rng,
                        std::vector<model::GripPoint>& grips, kin::CellQ& q_place,
                        BarSequenceReport& rep) {
    const BarGeo& g = bars_[static_cast<std::size_t>(i)];
    if (g.bar->shape != model::ShapeKind::kStraight) return false;
    for (double f : {0.20, 0.25, 0.30, 0.15, 0.35}) {
      GripOptions o = p_.grips;
      o.first_fraction = f;
      o.second_fraction = 1.0 - f;
      GripChoice gc = ChooseGrips(*g.bar, crossing_s_[static_cast<std::size_t>(i)], world_.X_CellCage(), o);
      if (gc.grips.size() != 2) continue;
      if (PlaceConfiguration(i, gc.grips, present, rng, q_place)) {
        grips = gc.grips;
        std::ostringstream m;
        m << "grips moved to " << f << " L / " << 1.0 - f << " L: at " << p_.grips.first_fraction << " / "
          << p_.grips.second_fraction << " L the placing robots cannot hold it";
        rep.notes.push_back(m.str());
        return true;
      }
    }
    return false;
  }
  bool TieReachable(int i, const model::TiePoint& tie, const kin::CellQ& q_scene,
                    const std::vector<int>& gripping, const col::BarMask& present,
                    geometry::RandomGenerator& rng);
  col::BarMask Mask(const std::vector<char>& present, int except) const {
    col::BarMask m = world_.NoBars();
    for (std::size_t k = 0; k < bars_.size(); ++k) {
      if (present[k] && static_cast<int>(k) != except && bars_[k].world >= 0) m.set(bars_[k].world, true);
    }
    return m;
  }
  // Support rules for removing bar c from `present` (order search and checks).
  bool SelfSupported(int c, const std::vector<char>& present_before) const;
  // "jig holders at <post>, <post>" when a support stands beyond each end of straight bar `g`
  // (SequencerParams::holder_reach_m), else "".
  std::string HeldByJig(const BarGeo& g) const;
  // The placing robots' tool bodies at the grips of bar i with the bar at X_CellBar: the
  // smallest clearance to the closed bars (links, hoops) in `mask` (surface distance; negative
  // = overlap), and that bar's cage index. Capsules of the cell's gripper; boxes as the capsule
  // along their longest axis through their centre that contains them. Closed bars only: a bar
  // threaded through closed links cannot be held by its grippers (rc1's longitudinal bars
  // through the stirrups); against open bars the oracle keeps to the bar alone as before (rc4's
  // and rc6's orders are the same as before; docs/decisions.md "Sequencing (2026-12-14,
  // morning)" says what that leaves open).
  std::pair<double, int> GripperClearance(int i, const RigidTransform& X_CellBar, const col::BarMask& mask) const;

  const planning::PlanningScene& scene_;
  const kin::CellModel& cell_;
  const col::CollisionWorld& world_;
  const model::Cage& cage_;
  const SequencerParams& p_;
  const planning::StopToken& stop_;
  SequenceResult& out_;
  col::QueryContext ctx_;
  geometry::RandomGenerator root_rng_;

  std::vector<BarGeo> bars_;
  // Per straight bar: the closed bars round it (ClosedBarsAround) and its grips' arc lengths;
  // per closed bar: the straight bars it is round between their grips (they go in before it).
  std::vector<std::vector<Enclosure>> around_;
  std::vector<std::pair<double, double>> grip_s_;
  std::vector<std::vector<int>> encloses_;
  // True when the straight bar i can be threaded out with the bars of `present` in place.
  bool Unenclosed(int i, const std::vector<char>& present, int* blocker) const {
    const auto& list = around_[static_cast<std::size_t>(i)];
    if (list.empty()) return true;
    const auto [g0, g1] = grip_s_[static_cast<std::size_t>(i)];
    bool below_only = true, above_only = true;
    for (const Enclosure& e : list) {
      if (!present[static_cast<std::size_t>(e.closed)]) continue;
      if (e.s_m >= g0) below_only = false;
      if (e.s_m <= g1) above_only = false;
      if (!below_only && !above_only) {
        if (blocker) *blocker = e.closed;
        return false;
      }
    }
    return true;
  }
  std::vector<std::string> labels_;
  std::map<std::int64_t, int> index_;  // bar id -> cage index
  std::vector<model::Crossing> crossings_;
  std::vector<bool> patterned_;
  std::vector<std::vector<model::GripPoint>> grips_;
  std::vector<std::vector<std::string>> grip_notes_;
  std::vector<std::vector<double>> crossing_s_;
  std::vector<geometry::SampledCurve> own_curves_;  // each bar's sampled centreline (arc lengths)
  // Tool bodies of the placing robots as capsules in their TCP frame (index = robot).
  struct ToolCapsule {
    Vector3d p0_Tcp, p1_Tcp;
    double radius = 0.0;
  };
  std::vector<ToolCapsule> tool_[3];
  // How far the placing tools reach along the thread axis of bar i (planner: thread_extra_m).
  std::vector<double> thread_extra_;
  Eigen::Vector2d cage_centre_xy_ = Eigen::Vector2d::Zero();
  double table_top_z_ = 0.0;
  double support_top_z_ = -1e9;
  bool on_table_ = false;
  std::vector<char> upright_;  // bent bars standing in a vertical plane: they rest on nothing
};

void Sequencer::Setup() {
  const RigidTransform X_CellCage = world_.X_CellCage();
  table_top_z_ = cell_.description().table.top_center_m.z();
  model::CrossingOptions co;
  co.gap_tolerance_m = world_.options().crossing_gap_m;
  crossings_ = model::FindCrossings(cage_, co);
  out_.stats.crossings = static_cast<int>(crossings_.size());
  patterned_ = SelectTieCrossings(cage_, crossings_, p_.tie_pattern);
  bars_.resize(cage_.bars.size());
  labels_.resize(cage_.bars.size());
  Eigen::Vector2d lo(1e9, 1e9), hi(-1e9, -1e9);
  double global_low = 1e9;
  for (std::size_t i = 0; i < cage_.bars.size(); ++i) {
    const model::Rebar& r = cage_.bars[i];
    BarGeo& g = bars_[i];
    g.bar = &r;
    g.world = world_.bar_index(r.id);
    index_[r.id.value()] = static_cast<int>(i);
    labels_[i] = "bar " + r.label();
    g.radius = 0.5 * r.diameter_m;
    g.points_Bar = r.SampledCenterline_Rebar().points;
    const RigidTransform X = X_CellCage * r.X_CageRebar;
    g.low_z = 1e9;
    g.high_z = -1e9;
    for (const Vector3d& pb : g.points_Bar) {
      const Vector3d pc = X * pb;
      g.points_Cell.push_back(pc);
      g.low_z = std::min(g.low_z, pc.z() - g.radius);
      g.high_z = std::max(g.high_z, pc.z() + g.radius);
      g.box.extend(pc);
      lo = lo.cwiseMin(pc.head<2>());
      hi = hi.cwiseMax(pc.head<2>());
    }
    // Mean height and centre weighted by length (samples are denser on bends).
    own_curves_.push_back(r.SampledCenterline_Rebar());
    double wsum = 0.0;
    Vector3d csum = Vector3d::Zero();
    for (std::size_t k = 0; k + 1 < g.points_Cell.size(); ++k) {
      const double w = (g.points_Cell[k + 1] - g.points_Cell[k]).norm();
      csum += w * 0.5 * (g.points_Cell[k] + g.points_Cell[k + 1]);
      wsum += w;
    }
    g.centre = wsum > 0 ? Vector3d(csum / wsum) : g.points_Cell.front();
    g.mean_z = g.centre.z();
    global_low = std::min(global_low, g.low_z);
    if (r.shape == model::ShapeKind::kStraight) {
      const auto& v = r.centerline_Rebar.vertices;
      if (v.size() >= 2) g.thread_axis_Bar = (v.back() - v.front()).normalized();
    } else if (r.shape == model::ShapeKind::kU || r.shape == model::ShapeKind::kL) {
      // U-bars slide out along their (parallel) legs, web first, exactly as the one-bar planner
      // threads them (bar_planner.cc); L-bars along their longer leg (the planner does not
      // thread L-bars yet; docs/sequencing.md).
      const auto& v = r.centerline_Rebar.vertices;
      if (v.size() >= 2) {
        const Vector3d first = v[0] - v[1], last = v[v.size() - 1] - v[v.size() - 2];
        const Vector3d leg = r.shape == model::ShapeKind::kU || first.norm() >= last.norm() ? first : last;
        if (leg.norm() > 1e-9) g.thread_axis_Bar = leg.normalized();
      }
    } else if (r.shape == model::ShapeKind::kClosedLink || r.shape == model::ShapeKind::kHoop) {
      g.thread_axis_Bar = geometry::SpreadOf(g.points_Bar).Smallest();
    }
  }
  cage_centre_xy_ = 0.5 * (lo + hi);
  for (std::size_t k = 0; k < crossings_.size(); ++k) {
    bars_[static_cast<std::size_t>(index_.at(crossings_[k].bar_a.value()))].crossings.push_back(k);
    bars_[static_cast<std::size_t>(index_.at(crossings_[k].bar_b.value()))].crossings.push_back(k);
  }
  // What each bar rests on.
  for (const model::Support& s : cage_.supports) {
    const RigidTransform X_CellSupport = X_CellCage * s.X_CageSupport;
    support_top_z_ = std::max(support_top_z_, X_CellSupport.translation().z() + 0.5 * s.size_m.z());
  }
  // The cage lies on the table (on spacers) only when its lowest bar is about a spacer above
  // the table top; a cage raised on a jig of its own has no bar on the table.
  const bool on_table =
      global_low - table_top_z_ <= cell_.description().table.spacer_height_m + p_.table_spacer_play_m;
  on_table_ = on_table;
  // A bent bar standing in a vertical plane (a closed link, a hoop, a U on its leg) touches the
  // table or a chair along one leg or at one point: it tips over out of its plane unless
  // something holds it (rebar-domain.md §6, rc1: pre-placed stirrups "need a jig or holding
  // robot"), so it does not rest.
  upright_.assign(bars_.size(), 0);
  for (std::size_t i = 0; i < bars_.size(); ++i) {
    const BarGeo& g = bars_[i];
    if (g.bar->shape == model::ShapeKind::kStraight || g.points_Cell.size() < 3) continue;
    const geometry::PointSpread spread = geometry::SpreadOf(g.points_Cell);
    const bool planar = spread.values(0) < 0.01 * spread.values(2);  // hook offsets aside
    upright_[i] = planar && std::abs(spread.Smallest().z()) < 0.5 ? 1 : 0;
  }
  for (std::size_t gi = 0; gi < bars_.size(); ++gi) {
    BarGeo& g = bars_[gi];
    if (upright_[gi]) continue;
    if (on_table && g.low_z <= global_low + p_.rest_tolerance_m) {
      g.rests = true;
      g.rests_on = "table";
      continue;
    }
    if (const std::string held = HeldByJig(g); !held.empty()) {
      g.rests = true;
      g.rests_on = held;
      continue;
    }
    for (const model::Support& s : cage_.supports) {
      const RigidTransform X_SupportCell = (X_CellCage * s.X_CageSupport).inverse();
      const Vector3d h = 0.5 * s.size_m;
      for (const Vector3d& pc : Densified(g.points_Cell, 0.01)) {
        const Vector3d q = X_SupportCell * pc;
        if (std::abs(q.x()) <= h.x() + g.radius && std::abs(q.y()) <= h.y() + g.radius &&
            std::abs(q.z() - h.z() - g.radius) <= p_.rest_tolerance_m) {
          g.rests = true;
          g.rests_on = "support " + s.name;
          break;
        }
      }
      if (g.rests) break;
    }
  }
  // Grips from the full cage's crossings.
  grips_.resize(bars_.size());
  for (std::size_t i = 0; i < bars_.size(); ++i) {
    std::vector<double> s;
    for (std::size_t k : bars_[i].crossings) {
      const model::Crossing& c = crossings_[k];
      s.push_back(c.bar_a == bars_[i].bar->id ? c.s_a_m : c.s_b_m);
    }
    GripChoice gc = ChooseGrips(*bars_[i].bar, s, X_CellCage, p_.grips);
    grips_[i] = std::move(gc.grips);
    grip_notes_.push_back(std::move(gc.notes));
    crossing_s_.push_back(std::move(s));
  }
  // Closed bars round straight bars.
  around_.assign(bars_.size(), {});
  grip_s_.assign(bars_.size(), {0.0, 0.0});
  encloses_.assign(bars_.size(), {});
  for (std::size_t i = 0; i < bars_.size(); ++i) {
    if (bars_[i].bar->shape != model::ShapeKind::kStraight || grips_[i].size() != 2) continue;
    around_[i] = ClosedBarsAround(cage_, static_cast<int>(i));
    const auto& v = bars_[i].bar->centerline_Rebar.vertices;
    const Vector3d d = (v.back() - v.front()).normalized();
    double g0 = (grips_[i][0].X_RebarGrip.translation() - v.front()).dot(d);
    double g1 = (grips_[i][1].X_RebarGrip.translation() - v.front()).dot(d);
    if (g0 > g1) std::swap(g0, g1);
    grip_s_[i] = {g0, g1};
    for (const Enclosure& e : around_[i]) {
      if (e.s_m > g0 && e.s_m < g1) encloses_[static_cast<std::size_t>(e.closed)].push_back(static_cast<int>(i));
    }
  }
  // The placing robots' tools (their grippers are rigid with the bar while it is extracted).
  for (int r : {0, 2}) {
    if (r >= static_cast<int>(cell_.description().robots.size())) continue;
    const kin::ToolDescription& tool = cell_.robot(r).tool;
    const RigidTransform X_TcpTool0 = tool.X_Tool0Tcp.inverse();
    auto in_tcp = [&](kin::Frame f, const Vector3d& p) -> Vector3d {
      return f == kin::Frame::kTcp ? p : Vector3d(X_TcpTool0 * p);
    };
    for (const kin::Capsule& c : tool.capsules) {
      tool_[r].push_back({in_tcp(c.frame, c.p0), in_tcp(c.frame, c.p1), c.radius_m});
    }
    for (const kin::Box& b : tool.boxes) {
      const RigidTransform X_TcpBox = b.frame == kin::Frame::kTcp ? b.X_FrameBox : X_TcpTool0 * b.X_FrameBox;
      int k = 0;
      for (int a = 1; a < 3; ++a) {
        if (b.size_m[a] > b.size_m[k]) k = a;
      }
      double r2 = 0.0;
      for (int a = 0; a < 3; ++a) {
        if (a != k) r2 += 0.25 * b.size_m[a] * b.size_m[a];
      }
      const Vector3d half = 0.5 * b.size_m[k] * X_TcpBox.rotation().col(k);
      tool_[r].push_back({X_TcpBox.translation() - half, X_TcpBox.translation() + half, std::sqrt(r2)});
    }
  }
  // As the one-bar planner (bar_planner.cc): closed links and hoops, slid off along their
  // normal, are threaded on by the farthest reach of a placing tool along that axis before the
  // lift counts.
  thread_extra_.assign(bars_.size(), 0.0);
  for (std::size_t i = 0; i < bars_.size(); ++i) {
    const model::ShapeKind shape = bars_[i].bar->shape;
    if (shape != model::ShapeKind::kClosedLink && shape != model::ShapeKind::kHoop) continue;
    if (bars_[i].thread_axis_Bar.norm() < 1e-9) continue;
    double extra = 0.0;
    for (const model::GripPoint& gp : grips_[i]) {
      if (gp.robot < 0 || gp.robot > 2) continue;
      const Vector3d a = (gp.X_RebarGrip.rotation().transpose() * bars_[i].thread_axis_Bar).normalized();
      const kin::ToolDescription& tool = cell_.robot(gp.robot).tool;
      const RigidTransform X_TcpTool0 = tool.X_Tool0Tcp.inverse();
      for (const kin::Capsule& c : tool.capsules) {
        for (const Vector3d& p : {c.p0, c.p1}) {
          const Vector3d q = c.frame == kin::Frame::kTcp ? p : Vector3d(X_TcpTool0 * p);
          extra = std::max(extra, std::abs(q.dot(a)) + c.radius_m);
        }
      }
      for (const kin::Box& b : tool.boxes) {
        const RigidTransform X_TcpBox = b.frame == kin::Frame::kTcp ? b.X_FrameBox : X_TcpTool0 * b.X_FrameBox;
        double half = 0.0;
        for (int k = 0; k < 3; ++k) half += 0.5 * b.size_m[k] * std::abs(X_TcpBox.rotation().col(k).dot(a));
        extra = std::max(extra, std::abs(X_TcpBox.translation().dot(a)) + half);
      }
    }
    thread_extra_[i] = extra;
  }
}

std::string Sequencer::HeldByJig(const BarGeo& g) const {
  const model::Rebar& r = *g.bar;
  if (r.shape != model::ShapeKind::kStraight || g.points_Cell.size() < 2) return "";
  const Vector3d a = g.points_Cell.front(), b = g.points_Cell.back();
  if ((b - a).norm() < 1e-6) return "";
  std::string names;
  for (const auto& [end, u] : {std::pair<Vector3d, Vector3d>{b, (b - a).normalized()},
                               std::pair<Vector3d, Vector3d>{a, (a - b).normalized()}}) {
    std::string found;
    for (const model::Support& s : cage_.supports) {
      const RigidTransform X_CellSupport = world_.X_CellCage() * s.X_CageSupport;
      const Eigen::Matrix3d& R = X_CellSupport.rotation();
      const Vector3d c = X_CellSupport.translation();
      const Vector3d h = 0.5 * s.size_m;
      // The support's extent along u (from the bar end) and across it (horizontally) and its top.
      double along_lo = 1e9, along_hi = -1e9, top = -1e9;
      for (int sx : {-1, 1}) {
        for (int sy : {-1, 1}) {
          for (int sz : {-1, 1}) {
            const Vector3d corner = c + R * Vector3d(sx * h.x(), sy * h.y(), sz * h.z());
            const double t = (corner - end).dot(u);
            along_lo = std::min(along_lo, t);
            along_hi = std::max(along_hi, t);
            top = std::max(top, corner.z());
          }
        }
      }
      if (along_lo < -1e-9 || along_lo > p_.holder_reach_m) continue;  // not just beyond the end
      if (top >= g.low_z) continue;                                     // not below the bar
      // The bar's axis, carried on beyond its end, passes over the support's footprint.
      const Vector3d over = end + (0.5 * (along_lo + along_hi)) * u;
      const Vector3d q = X_CellSupport.inverse() * Vector3d(over.x(), over.y(), c.z());
      if (std::abs(q.x()) > h.x() + 1e-9 || std::abs(q.y()) > h.y() + 1e-9) continue;
      found = s.name;
      break;
    }
    if (found.empty()) return "";
    names += (names.empty() ? "" : ", ") + found;
  }
  return "jig holders at " + names;
}

std::pair<double, int> Sequencer::GripperClearance(int i, const RigidTransform& X_CellBar,
                                                   const col::BarMask& mask) const {
  double best = 1e9;
  int who = -1;
  for (const model::GripPoint& gp : grips_[static_cast<std::size_t>(i)]) {
    if (gp.robot < 0 || gp.robot > 2) continue;
    const RigidTransform X_CellTcp = X_CellBar * gp.X_RebarGrip;
    for (const ToolCapsule& tc : tool_[gp.robot]) {
      const Vector3d p0 = X_CellTcp * tc.p0_Tcp, p1 = X_CellTcp * tc.p1_Tcp;
      const Eigen::AlignedBox3d box = CapsuleBox(p0, p1, tc.radius);
      for (std::size_t k = 0; k < bars_.size(); ++k) {
        const BarGeo& o = bars_[k];
        if (static_cast<int>(k) == i || o.world < 0 || !mask.test(o.world) || !box.intersects(o.box)) continue;
        if (o.bar->shape != model::ShapeKind::kClosedLink && o.bar->shape != model::ShapeKind::kHoop &&
            o.bar->shape != model::ShapeKind::kHelix) {
          continue;  // closed bars only (sequencer.h, GripperClearance)
        }
        for (std::size_t m = 0; m + 1 < o.points_Cell.size(); ++m) {
          const double d = geometry::SegmentSegmentDistance(p0, p1, o.points_Cell[m], o.points_Cell[m + 1]) -
                           tc.radius - o.radius;
          if (d < best) {
            best = d;
            who = static_cast<int>(k);
          }
        }
      }
    }
  }
  return {best, who};
}

bool Sequencer::HelixCheck() {
  bool ok = true;
  for (std::size_t i = 0; i < bars_.size(); ++i) {
    if (!IsNotInstallableBarByBar(*bars_[i].bar)) continue;
    ok = false;
    std::ostringstream m;
    m << Label(static_cast<int>(i)) << " (" << model::ToString(bars_[i].bar->shape) << ", "
      << bars_[i].bar->length_m() << " m developed) cannot be installed bar by bar: it winds "
      << "around the bars inside it, so the two grippers can neither carry it rigidly nor thread "
      << "it over bars already placed. Use the hoop variant (closed hoops at the helix pitch, "
      << "e.g. `rebarcell cage generate rc3`), or treat it as a pre-formed fixture: place the "
      << "helix by hand on a jig and let the cell thread the other bars into it.";
    Fail(InfeasibilityKind::kNotBarByBar, static_cast<int>(i), std::nullopt, m.str());
  }
  return ok;
}

bool Sequencer::EnclosureCheck() {
  const std::size_t n = bars_.size();
  std::vector<char> in(n, 0);
  std::vector<int> crossing_in(n, 0);  // crossings with bars already in
  std::size_t placed = 0;
  for (bool progress = true; progress;) {
    progress = false;
    for (std::size_t i = 0; i < n; ++i) {
      if (in[i]) continue;
      if (!bars_[i].rests && crossing_in[i] < p_.min_ties_per_bar) continue;
      if (std::any_of(encloses_[i].begin(), encloses_[i].end(), [&](int x) { return !in[static_cast<std::size_t>(x)]; })) {
        continue;
      }
      in[i] = 1;
      ++placed;
      progress = true;
      for (std::size_t k : bars_[i].crossings) {
        const model::Crossing& x = crossings_[k];
        ++crossing_in[static_cast<std::size_t>(index_.at((x.bar_a == bars_[i].bar->id ? x.bar_b : x.bar_a).value()))];
      }
    }
  }
  if (placed == n) return true;
  auto names = [&](const std::vector<int>& list) {
    std::ostringstream m;
    for (std::size_t k = 0; k < list.size() && k < 3; ++k) m << (k ? ", " : "") << bars_[static_cast<std::size_t>(list[k])].bar->label();
    if (list.size() > 3) m << ", ... (" << list.size() << " in all)";
    return m.str();
  };
  const std::string jig =
      (cage_.name == "rc1" || cage_.name == "rc2" || cage_.name == "rc3")
          ? "`rebarcell cage generate " + cage_.name + " --variant jig`, planned with --cell cells/beam-jig.json"
          : "as rc1's: `rebarcell cage generate rc1 --variant jig`";
  std::vector<int> upright, left;
  int stuck_straight = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (in[i]) continue;
    left.push_back(static_cast<int>(i));
    if (upright_[i]) upright.push_back(static_cast<int>(i));
    std::vector<int> between;
    for (const Enclosure& e : around_[i]) {
      if (e.s_m > grip_s_[i].first && e.s_m < grip_s_[i].second) between.push_back(e.closed);
    }
    if (between.empty()) continue;
    ++stuck_straight;
    std::ostringstream m;
    m << Label(static_cast<int>(i)) << " passes between its grips through " << between.size() << " closed bar(s) ("
      << names(between) << "): its grippers cannot be threaded through them, so it must be in place before all of "
      << "them; but nothing carries it then: it rests on "
      << (bars_[i].rests_on.empty() ? std::string("nothing (neither the table, a support nor jig holders)") : bars_[i].rests_on)
      << " and crosses " << crossing_in[i] << " bar(s) that can be in place before them (needs " << p_.min_ties_per_bar
      << "). Build it on a jig that holds the straight bars at their ends while the links are slid on over them ("
      << jig << ").";
    Fail(InfeasibilityKind::kEnclosedBar, static_cast<int>(i), std::nullopt, m.str());
  }
  std::ostringstream m;
  m << "no installation order: only " << placed << " of " << n << " bars can go in carried by what is in place "
    << "(resting, or crossing " << p_.min_ties_per_bar << " bars placed before) with every straight bar before "
    << "the closed links or hoops round it between its grips";
  if (!upright.empty()) {
    m << "; " << names(upright) << " stand upright on " << (on_table_ ? "the table" : "a support")
      << " and would tip over unless held, so they carry nothing";
  }
  if (stuck_straight > 0) {
    m << "; " << stuck_straight << " straight bar(s) would have to be threaded through closed bars by their "
      << "grippers (listed). Build it on a jig that holds the straight bars at their ends (" << jig << ").";
  } else {
    m << "; carried by nothing placed before them: " << names(left) << ".";
  }
  Fail(InfeasibilityKind::kEnclosedBar, std::nullopt, std::nullopt, m.str());
  return false;
}

Extraction Sequencer::Extract(int i, const std::vector<char>& present) {
  ++out_.stats.oracle_calls;
  const BarGeo& g = bars_[static_cast<std::size_t>(i)];
  Extraction ex;
  if (g.world < 0) {
    ex.message = Label(i) + " is not in the collision world";
    return ex;
  }
  const col::BarMask mask = Mask(present, i);
  planning::RebarPathTask rt;
  rt.X_CellBar_placed = world_.X_CellRebar(g.world);
  rt.points_Bar = g.points_Bar;
  rt.radius_m = g.radius;
  std::vector<Vector3d> grip_z;
  for (const model::GripPoint& gp : grips_[static_cast<std::size_t>(i)]) grip_z.push_back(gp.X_RebarGrip.rotation().col(2));
  rt.X_CellBar_fixture = planning::FixturePose(cell_.description().fixture.X_CellFixture,
                                               rt.X_CellBar_placed, g.points_Bar, grip_z);
  double top = std::max(table_top_z_, support_top_z_);
  for (std::size_t k = 0; k < bars_.size(); ++k) {
    if (present[k] && static_cast<int>(k) != i) top = std::max(top, bars_[k].high_z);
  }
  rt.cage_top_z_m = top;
  rt.cage_center_xy_m = cage_centre_xy_;
  rt.thread_axis_Bar = g.thread_axis_Bar;
  rt.thread_extra_m = thread_extra_[static_cast<std::size_t>(i)];
  const RebarId id = g.bar->id;
  // The grippers are rigid with the bar: a way out that takes them through a bar in place is
  // no way out (a straight bar threaded along its axis through closed stirrups: its grippers
  // would pass the stirrups). Contacts they have at the placed pose already do not count
  // unless they get deeper (the place configuration is checked with the robots later).
  const double grip_clearance0 = GripperClearance(i, rt.X_CellBar_placed, mask).first;
  planning::RebarPathScene scene;
  scene.neighbours = [&](const RigidTransform& X, double cutoff) {
    std::vector<planning::NeighbourDistance> nd;
    for (const col::BarDistance& d : col::BarNeighbourDistances(world_, ctx_, id, X, mask, cutoff)) {
      planning::NeighbourDistance n;
      n.bar = d.neighbour_id;
      n.name = world_.bar_label(d.neighbour);
      n.distance_m = d.distance_m;
      n.direction = d.direction_Cell;
      nd.push_back(n);
    }
    return nd;
  };
  scene.collides = [&](const RigidTransform& X) -> std::optional<planning::NeighbourDistance> {
    const col::CollisionReport rep = col::CheckBarPose(world_, ctx_, id, X, mask);
    if (rep.valid) {
      const auto [clear, who] = GripperClearance(i, X, mask);
      if (clear >= 0.0 || clear >= grip_clearance0 - 1e-4 || who < 0) return std::nullopt;
      planning::NeighbourDistance n;
      n.bar = bars_[static_cast<std::size_t>(who)].bar->id;
      n.name = "a gripper holding " + Label(i) + " vs " + Label(who);
      n.distance_m = clear;
      return n;
    }
    planning::NeighbourDistance n;
    const col::CollisionPair& c = rep.collisions.front();
    const col::BodyRef& other = c.a.type == col::BodyRef::Type::kHeldBar ? c.b : c.a;
    if (other.type == col::BodyRef::Type::kBar) n.bar = world_.bar_id(other.index);
    n.name = c.description;
    n.distance_m = c.distance_m;
    return n;
  };
  const planning::RebarPath path = planning::PlanRebarPath(scene, rt, p_.rebar_path, stop_);
  out_.stats.collision_checks += path.checks;
  // Only the extraction (push, lift or thread, until clear above the cage) decides: a bar that
  // is out of the cage but whose transport to the fixture hits something is a planner matter
  // (noted, not a reason to change the order).
  const bool extracted =
      std::any_of(path.phase.begin(), path.phase.end(),
                  [](planning::RebarPhase ph) { return ph == planning::RebarPhase::kLift; }) ||
      path.extraction_end > 0;
  ex.ok = path.status == planning::PlanStatus::kSuccess || (path.status == planning::PlanStatus::kExtractionBlocked && extracted);
  if (ex.ok && path.status != planning::PlanStatus::kSuccess) {
    ++out_.stats.transport_failures;
    ex.message = path.message;
  }
  if (!ex.ok) {
    ++out_.stats.extraction_failures;
    ex.message = path.message;
    if (path.blocking && path.blocking->bar) {
      auto it = index_.find(path.blocking->bar->value());
      if (it != index_.end()) ex.blocker = it->second;
    }
  }
  return ex;
}

bool Sequencer::SelfSupported(int c, const std::vector<char>& present_before) const {
  const BarGeo& g = bars_[static_cast<std::size_t>(c)];
  if (g.rests) return true;
  int n = 0;
  for (std::size_t k : g.crossings) {
    const model::Crossing& x = crossings_[k];
    const int other = index_.at((x.bar_a == g.bar->id ? x.bar_b : x.bar_a).value());
    if (other != c && present_before[static_cast<std::size_t>(other)]) ++n;
  }
  return n >= p_.min_ties_per_bar;
}

std::vector<int> Sequencer::SearchOrder() {
  const int n = static_cast<int>(bars_.size());
  std::vector<char> present(static_cast<std::size_t>(n), 1);
  // Crossings of each bar with bars still present.
  std::vector<int> count(static_cast<std::size_t>(n), 0);
  auto other_of = [&](std::size_t k, int i) {
    const model::Crossing& x = crossings_[k];
    return index_.at((x.bar_a == bars_[static_cast<std::size_t>(i)].bar->id ? x.bar_b : x.bar_a).value());
  };
  for (int i = 0; i < n; ++i) count[static_cast<std::size_t>(i)] = static_cast<int>(bars_[static_cast<std::size_t>(i)].crossings.size());
  auto set_present = [&](int i, bool on) {
    present[static_cast<std::size_t>(i)] = on ? 1 : 0;
    for (std::size_t k : bars_[static_cast<std::size_t>(i)].crossings) count[static_cast<std::size_t>(other_of(k, i))] += on ? 1 : -1;
  };
  // Heuristic rank: top layer first, outside first, id.
  std::vector<int> ranked(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) ranked[static_cast<std::size_t>(i)] = i;
  auto key = [&](int i) {
    const BarGeo& g = bars_[static_cast<std::size_t>(i)];
    const long layer = std::lround(g.mean_z / 0.01);
    const long out = std::lround((g.centre.head<2>() - cage_centre_xy_).norm() / 0.01);
    return std::make_tuple(-layer, -out, g.bar->id.value());
  };
  std::sort(ranked.begin(), ranked.end(), [&](int a, int b) { return key(a) < key(b); });

  // "A layer at a time": bars with no present bar above them that crosses them come first
  // (they are free to leave), in heuristic order; then the others, in heuristic order.
  auto RankFree = [&](const std::vector<char>& pres, const std::vector<int>& base) {
    std::vector<int> free_bars, covered;
    for (int c : base) {
      if (!pres[static_cast<std::size_t>(c)]) continue;
      bool under = false;
      const BarGeo& g = bars_[static_cast<std::size_t>(c)];
      for (std::size_t k : g.crossings) {
        const int x = other_of(k, c);
        if (pres[static_cast<std::size_t>(x)] && bars_[static_cast<std::size_t>(x)].mean_z > g.mean_z + 0.005) {
          under = true;
          break;
        }
      }
      (under ? covered : free_bars).push_back(c);
    }
    free_bars.insert(free_bars.end(), covered.begin(), covered.end());
    return free_bars;
  };
  // Removing c keeps every other present bar supported and everything connected to a rest.
  std::vector<int> mark(static_cast<std::size_t>(n), 0);
  int stamp = 0;
  // -1: fine; >= 0: a bar that would be left with too few crossings (it depends on c and
  // should go first); -2: what is left would not be connected to a rest.
  auto remainder_ok = [&](int c) -> int {
    for (std::size_t k : bars_[static_cast<std::size_t>(c)].crossings) {
      const int x = other_of(k, c);
      if (!present[static_cast<std::size_t>(x)] || bars_[static_cast<std::size_t>(x)].rests) continue;
      int mult = 0;
      for (std::size_t k2 : bars_[static_cast<std::size_t>(x)].crossings) {
        if (other_of(k2, x) == c) ++mult;
      }
      if (count[static_cast<std::size_t>(x)] - mult < p_.min_ties_per_bar) return x;
    }
    ++stamp;
    std::deque<int> q;
    int reached = 0, total = 0;
    for (int i = 0; i < n; ++i) {
      if (!present[static_cast<std::size_t>(i)] || i == c) continue;
      ++total;
      if (bars_[static_cast<std::size_t>(i)].rests) {
        mark[static_cast<std::size_t>(i)] = stamp;
        q.push_back(i);
      }
    }
    while (!q.empty()) {
      const int i = q.front();
      q.pop_front();
      ++reached;
      for (std::size_t k : bars_[static_cast<std::size_t>(i)].crossings) {
        const int x = other_of(k, i);
        if (x == c || !present[static_cast<std::size_t>(x)] || mark[static_cast<std::size_t>(x)] == stamp) continue;
        mark[static_cast<std::size_t>(x)] = stamp;
        q.push_back(x);
      }
    }
    return reached == total ? -1 : -2;
  };

  struct Frame {
    bool ranked_done = false;
    std::deque<int> priority;
    std::set<int> tried;
    std::vector<int> ranked;
    std::size_t next = 0;
    std::vector<int> deferred;
    bool retrying = false;
    std::size_t next_deferred = 0;
  };
  std::vector<Frame> frames(1);
  std::vector<int> removed;
  std::map<int, int> blocked_by;  // bar -> blocking bar of its last failed extraction
  std::map<int, std::string> why;
  std::map<int, std::string> extraction_why;  // the last failed extraction of each bar
  const int max_calls = std::max(1, p_.max_oracle_calls_per_bar) * n;
  bool exhausted = false;
  while (static_cast<int>(removed.size()) < n) {
    if (stop_.stop_requested()) {
      Fail(InfeasibilityKind::kCancelled, std::nullopt, std::nullopt, "cancelled during the order search");
      return {};
    }
    if (out_.stats.oracle_calls >= max_calls) {
      exhausted = true;
      break;
    }
    Frame& f = frames.back();
    int chosen = -1;
    auto try_bar = [&](int c, bool use_cache) -> bool {
      // A straight bar comes out only when the closed bars round it still in place all lie on
      // one side beyond its grips (ClosedBarsAround).
      if (int x = -1; !Unenclosed(c, present, &x)) {
        ++out_.stats.enclosure_skips;
        why[c] = Label(c) + " passes through " + Label(x) + " and others still in place on both sides of its grips "
                 "or between them: its grippers cannot be threaded through them";
        return false;
      }
      if (!SelfSupported(c, [&] {
            std::vector<char> before = present;
            before[static_cast<std::size_t>(c)] = 0;
            return before;
          }())) {
        ++out_.stats.support_rejections;
        why[c] = Label(c) + " would have nothing to carry it: it rests on nothing and crosses fewer than " +
                 std::to_string(p_.min_ties_per_bar) + " bars placed before it";
        return false;
      }
      const int dependent = remainder_ok(c);
      if (dependent != -1) {
        ++out_.stats.support_rejections;
        why[c] = "taking " + Label(c) + " out would leave " +
                 (dependent >= 0 ? Label(dependent) + " with fewer than " + std::to_string(p_.min_ties_per_bar) + " crossings"
                                 : std::string("bars not connected to anything resting on the table or a chair"));
        // Dependency first: the bar that needs c is tried next.
        if (dependent >= 0 && !f.tried.count(dependent)) f.priority.push_back(dependent);
        return false;
      }
      if (use_cache) {
        auto it = blocked_by.find(c);
        if (it != blocked_by.end() && it->second >= 0 && present[static_cast<std::size_t>(it->second)]) {
          f.deferred.push_back(c);
          return false;
        }
      }
      const Extraction ex = Extract(c, present);
      if (ex.ok) return true;
      blocked_by[c] = ex.blocker;
      why[c] = Label(c) + ": " + ex.message;
      extraction_why[c] = why[c];
      return false;
    };
    if (!f.ranked_done) {
      f.ranked = RankFree(present, ranked);
      f.ranked_done = true;
    }
    if (!f.retrying) {
      while (f.next < f.ranked.size() || !f.priority.empty()) {
        int c;
        if (!f.priority.empty()) {
          c = f.priority.front();
          f.priority.pop_front();
        } else {
          c = f.ranked[f.next++];
        }
        if (!present[static_cast<std::size_t>(c)] || !f.tried.insert(c).second) continue;
        if (try_bar(c, true)) {
          chosen = c;
          break;
        }
      }
      if (chosen < 0) f.retrying = true;
    }
    if (chosen < 0 && f.retrying) {
      while (f.next_deferred < f.deferred.size()) {
        const int c = f.deferred[f.next_deferred++];
        if (try_bar(c, false)) {
          chosen = c;
          break;
        }
      }
    }
    if (chosen >= 0) {
      set_present(chosen, false);
      removed.push_back(chosen);
      frames.emplace_back();
      continue;
    }
    // Dead end: put the last removed bar back and try the next candidate before it.
    if (removed.empty() || out_.stats.backtracks >= p_.max_backtracks) {
      exhausted = true;
      break;
    }
    frames.pop_back();
    set_present(removed.back(), true);
    removed.pop_back();
    ++out_.stats.backtracks;
  }
  if (exhausted) {
    std::ostringstream m;
    m << "no installation order found within " << p_.max_backtracks << " backtracks and "
      << max_calls << " extraction checks; " << removed.size() << " of " << n
      << " bars could be taken out of the finished cage; the rest cannot leave:";
    int listed = 0;
    for (int i : ranked) {
      if (!present[static_cast<std::size_t>(i)]) continue;
      if (listed++ >= 12) continue;
      m << "\n  " << (why.count(i) ? why[i] : Label(i) + ": not tried");
      if (extraction_why.count(i) && extraction_why[i] != why[i]) m << " (earlier: " << extraction_why[i] << ")";
    }
    Fail(InfeasibilityKind::kBudgetExhausted, std::nullopt, std::nullopt, m.str());
    for (int i : ranked) {
      if (present[static_cast<std::size_t>(i)] && why.count(i)) {
        Fail(InfeasibilityKind::kExtractionBlocked, i, std::nullopt, why[i]);
        break;
      }
    }
    return {};
  }
  return std::vector<int>(removed.rbegin(), removed.rend());
}

Vector3d Sequencer::ChooseApproach(const TieDraft& d, const std::vector<int>& pos) const {
  const model::Crossing& c = crossings_[d.crossing];
  const Eigen::Matrix3d R_CellCage = world_.X_CellCage().rotation();
  const Vector3d p = world_.X_CellCage() * c.p_Cage;
  const Vector3d centre(cage_centre_xy_.x(), cage_centre_xy_.y(), p.z());
  const double ra = bars_[static_cast<std::size_t>(d.a)].radius, rb = bars_[static_cast<std::size_t>(d.b)].radius;
  const int pos_b = pos[static_cast<std::size_t>(d.b)];
  Vector3d best = Vector3d::Zero();
  double best_score = -1e18;
  for (const Vector3d& z_Cage : ApproachCandidates(c)) {
    const Vector3d z = R_CellCage * z_Cage;
    const Vector3d s0 = p - (ra + rb + 0.005) * z;
    const Vector3d s1 = p - p_.tie_tool_length_m * z;
    double clearance = std::min(s0.z(), s1.z()) - table_top_z_ - p_.tie_tool_radius_m;
    const Eigen::AlignedBox3d seg = CapsuleBox(s0, s1, p_.tie_tool_radius_m);
    for (std::size_t k = 0; k < bars_.size(); ++k) {
      if (pos[k] > pos_b) continue;  // not yet in place
      const BarGeo& g = bars_[k];
      if (!seg.intersects(g.box)) continue;
      // The tie's own two bars count too, away from the crossing: the tool must not reach the
      // crossing through the other side of the bar being tied (a stirrup's bottom leg tied
      // from above, through its own top leg).
      const bool own = static_cast<int>(k) == d.a || static_cast<int>(k) == d.b;
      const double s_own = static_cast<int>(k) == d.b ? d.s_b : (c.bar_a == g.bar->id ? c.s_a_m : c.s_b_m);
      const double skip = p_.tie_tool_radius_m + g.radius + 0.02;
      const geometry::SampledCurve* curve = own ? &own_curves_[k] : nullptr;
      for (std::size_t m = 0; m + 1 < g.points_Cell.size(); ++m) {
        const Vector3d& pa = g.points_Cell[m];
        const Vector3d& pb = g.points_Cell[m + 1];
        if (!own) {
          clearance = std::min(clearance, geometry::SegmentSegmentDistance(s0, s1, pa, pb) - g.radius - p_.tie_tool_radius_m);
          continue;
        }
        // The parts of this sample segment farther than `skip` along the bar from the crossing
        // (a straight bar is one segment: its part at the crossing is the bar passing by).
        const double sa = curve->s[m], sb = curve->s[m + 1];
        if (sb - sa < 1e-12) continue;
        auto at = [&](double sv) { return Vector3d(pa + ((sv - sa) / (sb - sa)) * (pb - pa)); };
        for (const auto& [lo, hi] : {std::pair<double, double>{sa, std::min(sb, s_own - skip)},
                                     std::pair<double, double>{std::max(sa, s_own + skip), sb}}) {
          if (hi <= lo) continue;
          // Hooks and bends of the tie's own bars right at the crossing are what the tool's
          // nose ties (the collision model allows that contact), not something in its way.
          const Vector3d q0 = at(lo), q1 = at(hi);
          if (geometry::SegmentSegmentDistance(p, p, q0, q1) < skip) continue;
          clearance = std::min(clearance, geometry::SegmentSegmentDistance(s0, s1, at(lo), at(hi)) - g.radius -
                                              p_.tie_tool_radius_m);
        }
      }
    }
    // The cage's supports (a jig's posts) standing in the cell.
    for (const model::Support& sup : cage_.supports) {
      const RigidTransform X_SupportCell = (world_.X_CellCage() * sup.X_CageSupport).inverse();
      const Vector3d h = 0.5 * sup.size_m;
      for (int m = 0; m <= 35; ++m) {
        const Vector3d q = X_SupportCell * (s0 + (m / 35.0) * (s1 - s0));
        const Vector3d out_of_box = (q.cwiseAbs() - h).cwiseMax(0.0);
        clearance = std::min(clearance, out_of_box.norm() - p_.tie_tool_radius_m);
      }
    }
    // Open first; then from above (z down); then from outside (z towards the cage centre).
    Vector3d inward = centre - p;
    inward.z() = 0;
    const double out = inward.norm() > 1e-9 ? inward.normalized().dot(z) : 0.0;
    const double score = (clearance >= 0 ? 1000.0 : 100.0 * clearance) + 10.0 * (-z.z()) + out;
    if (score > best_score + 1e-12) {
      best_score = score;
      best = z_Cage;
    }
  }
  return best;
}

std::vector<std::vector<TieDraft>> Sequencer::DraftTies(const std::vector<int>& order) {
  const std::size_t n = bars_.size();
  std::vector<int> pos(n, 0);
  for (std::size_t k = 0; k < order.size(); ++k) pos[static_cast<std::size_t>(order[k])] = static_cast<int>(k);
  std::vector<std::vector<TieDraft>> per_bar(n);
  std::vector<std::vector<TieDraft>> spare(n);
  for (std::size_t k = 0; k < crossings_.size(); ++k) {
    const model::Crossing& c = crossings_[k];
    int a = index_.at(c.bar_a.value()), b = index_.at(c.bar_b.value());
    double s_b = c.s_b_m;
    if (pos[static_cast<std::size_t>(a)] > pos[static_cast<std::size_t>(b)]) {
      std::swap(a, b);
      s_b = c.s_a_m;
    }
    TieDraft d{k, a, b, s_b, static_cast<bool>(patterned_[k])};
    (patterned_[k] ? per_bar : spare)[static_cast<std::size_t>(b)].push_back(d);
  }
  for (std::size_t b = 0; b < n; ++b) {
    std::vector<TieDraft>& ties = per_bar[b];
    if (bars_[b].rests || static_cast<int>(ties.size()) >= p_.min_ties_per_bar) continue;
    // Top up from the other crossings with earlier bars: perpendicular first, each as far along
    // the bar from the ties it has as possible.
    std::vector<TieDraft>& pool = spare[b];
    while (static_cast<int>(ties.size()) < p_.min_ties_per_bar && !pool.empty()) {
      std::size_t best = 0;
      double best_score = -1e18;
      for (std::size_t k = 0; k < pool.size(); ++k) {
        double gap = 1e3;
        for (const TieDraft& t : ties) gap = std::min(gap, std::abs(t.s_b - pool[k].s_b));
        const double score = (IsPerpendicularCrossing(crossings_[pool[k].crossing]) ? 1e4 : 0.0) + gap;
        if (score > best_score + 1e-12) {
          best_score = score;
          best = k;
        }
      }
      ties.push_back(pool[best]);
      pool.erase(pool.begin() + static_cast<std::ptrdiff_t>(best));
    }
  }
  // Order: along the bar, ties near a grip last (they may need that robot released).
  for (std::size_t b = 0; b < n; ++b) {
    std::vector<Vector3d> grip_p;
    const RigidTransform X_CageRebar = bars_[b].bar->X_CageRebar;
    for (const model::GripPoint& g : grips_[b]) grip_p.push_back(X_CageRebar * g.X_RebarGrip.translation());
    auto near = [&](const TieDraft& d) {
      for (const Vector3d& gp : grip_p) {
        if ((crossings_[d.crossing].p_Cage - gp).norm() < kNearGripM) return true;
      }
      return false;
    };
    std::stable_sort(per_bar[b].begin(), per_bar[b].end(), [&](const TieDraft& x, const TieDraft& y) {
      const bool nx = near(x), ny = near(y);
      if (nx != ny) return !nx;
      return x.s_b < y.s_b;
    });
  }
  return per_bar;
}

bool Sequencer::PlaceConfiguration(int i, const std::vector<model::GripPoint>& grips,
                                   const col::BarMask& present, geometry::RandomGenerator& rng,
                                   kin::CellQ& q_place) {
  // As the one-bar planner does (seed §5.2): candidates per placing robot from gantry samples
  // on its own side of the bar (phi0 = pi for robot 1, 0 for robot 3) and every IK solution,
  // each checked alone; then pairs, widest spread along x first, checked together.
  const BarGeo& g = bars_[static_cast<std::size_t>(i)];
  const RigidTransform X_placed = world_.X_CellRebar(g.world);
  col::StateQuery query;
  query.present = present;
  query.held = col::HeldBar::InCell(g.bar->id, X_placed, {0, 2});
  const kin::CellQ home = cell_.home();
  struct Cand {
    Vector3d gantry;
    kin::ArmQ arm;
  };
  std::vector<Cand> cands[3];
  constexpr std::size_t kWanted = 6;
  for (const model::GripPoint& gp : grips) {
    const int r = gp.robot;
    const RigidTransform X_grip = X_placed * gp.X_RebarGrip;
    const double phi0 = r == 0 ? M_PI : 0.0;
    const kin::ArmQ arm_home = home.segment<6>(kin::CellJointIndex(r, 3));
    for (int s = 0; s < p_.place_samples && cands[r].size() < kWanted; ++s) {
      ++out_.stats.place_samples;
      const auto gxyz = planning::SampleGantry(cell_, r, X_grip, phi0, 1.5, 2.5, rng);
      if (!gxyz) continue;
      const kin::IkResult ik = kin::SolveArmAtGantry(cell_, r, *gxyz, X_grip, arm_home);
      for (std::size_t k = 0; k < ik.solutions.size() && k < 8 && cands[r].size() < kWanted; ++k) {
        kin::CellQ q = home;
        q.segment<3>(kin::CellJointIndex(r, 0)) = *gxyz;
        q.segment<6>(kin::CellJointIndex(r, 3)) = ik.solutions[k];
        q = cell_.WithSafePosition(q, kTyingRobot);
        if (!cell_.IsValidState(q)) continue;
        ++out_.stats.collision_checks;
        col::StateQuery alone;
        alone.present = present;
        alone.held = col::HeldBar::InCell(g.bar->id, X_placed, std::vector<int>{r});
        if (!col::IsStateValid(world_, ctx_, Eigen::VectorXd(q), alone)) continue;
        cands[r].push_back({*gxyz, ik.solutions[k]});
      }
    }
  }
  if (cands[0].empty() || cands[2].empty()) return false;
  std::vector<std::tuple<double, std::size_t, std::size_t>> pairs;
  for (std::size_t a = 0; a < cands[0].size(); ++a) {
    for (std::size_t b = 0; b < cands[2].size(); ++b) {
      pairs.emplace_back(-(cands[2][b].gantry.x() - cands[0][a].gantry.x()), a, b);
    }
  }
  std::sort(pairs.begin(), pairs.end());
  for (const auto& [spread, a, b] : pairs) {
    kin::CellQ q = home;
    q.segment<3>(kin::CellJointIndex(0, 0)) = cands[0][a].gantry;
    q.segment<6>(kin::CellJointIndex(0, 3)) = cands[0][a].arm;
    q.segment<3>(kin::CellJointIndex(2, 0)) = cands[2][b].gantry;
    q.segment<6>(kin::CellJointIndex(2, 3)) = cands[2][b].arm;
    q = cell_.WithSafePosition(q, kTyingRobot);
    if (!cell_.IsValidState(q)) continue;
    ++out_.stats.collision_checks;
    if (!col::IsStateValid(world_, ctx_, Eigen::VectorXd(q), query)) continue;
    q_place = q;
    return true;
  }
  return false;
}

bool Sequencer::TieReachable(int i, const model::TiePoint& tie, const kin::CellQ& q_scene,
                             const std::vector<int>& gripping, const col::BarMask& present,
                             geometry::RandomGenerator& rng) {
  const BarGeo& g = bars_[static_cast<std::size_t>(i)];
  const RigidTransform X_placed = world_.X_CellRebar(g.world);
  const RigidTransform X_CellTie = world_.X_CellCage() * tie.X_CageTie;
  const double sep = cell_.description().min_gantry_x_separation_m;
  const double x_lo = q_scene[kin::CellJointIndex(0, 0)] + sep;
  const double x_hi = q_scene[kin::CellJointIndex(2, 0)] - sep;
  if (x_hi < x_lo) return false;
  col::StateQuery query;
  query.present = present;
  query.held = col::HeldBar::InCell(g.bar->id, X_placed, gripping);
  query.tie = col::ActiveTie{tie.bar_a, tie.bar_b, kTyingRobot};
  const kin::ArmQ arm_home = cell_.home().segment<6>(kin::CellJointIndex(kTyingRobot, 3));
  for (int s = 0; s < p_.tie_samples; ++s) {
    ++out_.stats.tie_samples;
    const double roll = rng.Uniform(-M_PI, M_PI);
    const RigidTransform X_tcp = X_CellTie * RigidTransform(geometry::RotZ(roll), Vector3d::Zero());
    const auto gxyz = planning::SampleGantry(cell_, kTyingRobot, X_tcp, std::nullopt, 1.5, 2.5, rng);
    if (!gxyz || gxyz->x() < x_lo || gxyz->x() > x_hi) continue;
    const kin::IkResult ik = kin::SolveArmAtGantry(cell_, kTyingRobot, *gxyz, X_tcp, arm_home);
    for (std::size_t k = 0; k < ik.solutions.size() && k < 4; ++k) {
      kin::CellQ q = q_scene;
      q.segment<3>(kin::CellJointIndex(kTyingRobot, 0)) = *gxyz;
      q.segment<6>(kin::CellJointIndex(kTyingRobot, 3)) = ik.solutions[k];
      if (!cell_.IsValidState(q)) continue;
      ++out_.stats.collision_checks;
      if (!col::IsStateValid(world_, ctx_, Eigen::VectorXd(q), query)) continue;
      const kin::IkResult app =
          kin::SolveArmAtGantry(cell_, kTyingRobot, *gxyz, X_tcp * TransZ(-p_.tie_approach_m), ik.solutions[k]);
      if (app.solutions.empty()) continue;
      kin::CellQ qa = q;
      qa.segment<6>(kin::CellJointIndex(kTyingRobot, 3)) = app.solutions.front();
      if (!cell_.IsValidState(qa)) continue;
      ++out_.stats.collision_checks;
      if (!col::IsStateValid(world_, ctx_, Eigen::VectorXd(qa), query)) continue;
      return true;
    }
  }
  return false;
}

void Sequencer::PlanInstructions(const std::vector<int>& order,
                                 const std::vector<std::vector<model::TiePoint>>& ties,
                                 std::vector<std::vector<model::GripPoint>>& grips,
                                 bool decide_releases,
                                 const std::map<std::int64_t, std::vector<model::Release>>& supplied_releases) {
  std::vector<char> present(bars_.size(), 0);
  for (std::size_t k = 0; k < order.size(); ++k) {
    const int i = order[k];
    const BarGeo& g = bars_[static_cast<std::size_t>(i)];
    BarSequenceReport& rep = out_.bars[k];
    model::TieInstruction instr;
    instr.bar = g.bar->id;
    for (const model::TiePoint& t : ties[k]) instr.tie_order.push_back(t.id);
    if (stop_.stop_requested()) {
      Fail(InfeasibilityKind::kCancelled, std::nullopt, std::nullopt, "cancelled while checking ties");
      return;
    }
    if (p_.check_reachability && g.world >= 0) {
      geometry::RandomGenerator rng = root_rng_.Fork(static_cast<std::uint64_t>(g.bar->id.value()));
      const col::BarMask mask = Mask(present, i);
      kin::CellQ q_place;
      if (grips[k].size() != 2) {
        Fail(InfeasibilityKind::kNoPlaceConfiguration, i, std::nullopt,
             Label(i) + " needs one grip for robot 1 and one for robot 3");
      } else if (!PlaceConfiguration(i, grips[k], mask, rng, q_place) &&
                 !(decide_releases && AlternativeGrips(i, mask, rng, grips[k], q_place, rep))) {
        std::ostringstream m;
        m << "robots 1 and 3 cannot hold " << Label(i) << " at its grips in its place (no "
          << "collision-free IK solution in " << p_.place_samples << " gantry samples, seed "
          << p_.seed << ")";
        Fail(InfeasibilityKind::kNoPlaceConfiguration, i, std::nullopt, m.str());
      } else {
        rep.place_checked = true;
        std::vector<int> holders = {0, 2};
        std::vector<int> released;
        int made = 0;
        std::vector<model::Release> supplied;
        if (!decide_releases) {
          auto it = supplied_releases.find(g.bar->id.value());
          if (it != supplied_releases.end()) supplied = it->second;
        }
        auto scene_q = [&](const std::vector<int>& rel) {
          kin::CellQ q = q_place;
          for (int r : rel) q = cell_.WithSafePosition(q, r);
          return q;
        };
        for (const model::TiePoint& t : ties[k]) {
          if (!decide_releases) {
            for (const model::Release& r : supplied) {
              if (r.before_tie == t.id && std::find(released.begin(), released.end(), r.robot) == released.end()) {
                released.push_back(r.robot);
                std::erase(holders, r.robot);
              }
            }
          }
          if (TieReachable(i, t, scene_q(released), holders, mask, rng)) {
            ++made;
            continue;
          }
          bool done = false;
          if (decide_releases && (made >= p_.min_ties_per_bar || g.rests)) {
            // Release the robot gripping nearest the tie first, then the other, then both.
            const Vector3d p_tie = world_.X_CellCage() * t.X_CageTie.translation();
            std::vector<std::pair<double, int>> by_dist;
            for (const model::GripPoint& gp : grips[k]) {
              if (std::find(holders.begin(), holders.end(), gp.robot) == holders.end()) continue;
              by_dist.push_back({((world_.X_CellRebar(g.world) * gp.X_RebarGrip).translation() - p_tie).norm(), gp.robot});
            }
            std::sort(by_dist.begin(), by_dist.end());
            std::vector<std::vector<int>> options;
            for (const auto& [dist, r] : by_dist) options.push_back({r});
            if (by_dist.size() == 2) options.push_back({by_dist[0].second, by_dist[1].second});
            for (const std::vector<int>& opt : options) {
              std::vector<int> rel = released, hold = holders;
              for (int r : opt) {
                rel.push_back(r);
                std::erase(hold, r);
              }
              if (TieReachable(i, t, scene_q(rel), hold, mask, rng)) {
                for (int r : opt) {
                  instr.releases.push_back({t.id, r});
                  ++out_.stats.releases;
                }
                released = rel;
                holders = hold;
                ++made;
                done = true;
                break;
              }
            }
          }
          if (!done) {
            std::ostringstream m;
            m << "robot 2 cannot reach tie #" << t.id.value() << " of " << Label(i) << " with "
              << Label(index_.at(t.bar_a.value())) << " (" << p_.tie_samples << " samples";
            if (holders.empty()) {
              m << ", no robot holding the bar";
            } else {
              m << ", robot" << (holders.size() > 1 ? "s " : " ");
              for (std::size_t h = 0; h < holders.size(); ++h) m << (h ? " and " : "") << holders[h] + 1;
              m << " holding it";
            }
            if (decide_releases && made < p_.min_ties_per_bar && !g.rests) {
              m << "; releasing a robot is not allowed before the bar has " << p_.min_ties_per_bar << " ties";
            }
            m << ", seed " << p_.seed << ")";
            Fail(InfeasibilityKind::kNoTieConfiguration, i, t.id, m.str());
          }
        }
      }
    }
    if (decide_releases) {
      rep.releases = instr.releases;
    } else {
      auto it = supplied_releases.find(g.bar->id.value());
      if (it != supplied_releases.end()) instr.releases = it->second;
      rep.releases = instr.releases;
    }
    if (decide_releases) out_.sequence.tie_instructions.push_back(std::move(instr));
    present[static_cast<std::size_t>(i)] = 1;
  }
}

void Sequencer::Generate() {
  Setup();
  if (!HelixCheck()) return;
  if (!EnclosureCheck()) return;
  const std::vector<int> order = SearchOrder();
  if (order.empty()) return;
  const std::vector<std::vector<TieDraft>> drafts = DraftTies(order);
  std::vector<int> pos(bars_.size(), 0);
  for (std::size_t k = 0; k < order.size(); ++k) pos[static_cast<std::size_t>(order[k])] = static_cast<int>(k);
  model::SupplementaryData& seq = out_.sequence;
  std::vector<std::vector<model::TiePoint>> ties(order.size());
  std::vector<std::vector<model::GripPoint>> grips(order.size());
  std::int64_t next_tie = 0;
  out_.bars.resize(order.size());
  for (std::size_t k = 0; k < order.size(); ++k) {
    const int i = order[k];
    const BarGeo& g = bars_[static_cast<std::size_t>(i)];
    seq.installation_order.push_back(g.bar->id);
    grips[k] = grips_[static_cast<std::size_t>(i)];
    for (const TieDraft& d : drafts[static_cast<std::size_t>(i)]) {
      const model::Crossing& c = crossings_[d.crossing];
      model::TiePoint t;
      t.id = TieId(next_tie++);
      t.bar_a = bars_[static_cast<std::size_t>(d.a)].bar->id;
      t.bar_b = g.bar->id;
      t.X_CageTie = TieFrame(c, t.bar_a, ChooseApproach(d, pos));
      ties[k].push_back(t);
      seq.ties.push_back(t);
    }
    BarSequenceReport& rep = out_.bars[k];
    rep.bar = g.bar->id;
    rep.label = g.bar->label();
    rep.position = static_cast<int>(k);
    rep.rests = g.rests;
    rep.rests_on = g.rests_on;
    rep.ties = static_cast<int>(ties[k].size());
    if (!g.rests && rep.ties < p_.min_ties_per_bar) {
      Fail(InfeasibilityKind::kTooFewTies, i, std::nullopt,
           Label(i) + " has only " + std::to_string(rep.ties) + " crossings with bars placed before it (needs " +
               std::to_string(p_.min_ties_per_bar) + ")");
    }
  }
  out_.stats.ties = static_cast<int>(seq.ties.size());
  PlanInstructions(order, ties, grips, true, {});
  for (std::size_t k = 0; k < order.size(); ++k) {
    for (const model::GripPoint& gp : grips[k]) seq.grips.push_back(gp);
    for (const std::string& note : grip_notes_[static_cast<std::size_t>(order[k])]) out_.bars[k].notes.push_back(note);
  }
}

void Sequencer::Check(const model::SupplementaryData& supplied) {
  Setup();
  out_.sequence = supplied;
  HelixCheck();
  // The order: every bar once.
  std::vector<int> order;
  std::vector<int> pos(bars_.size(), -1);
  for (std::size_t k = 0; k < supplied.installation_order.size(); ++k) {
    const RebarId id = supplied.installation_order[k];
    auto it = index_.find(id.value());
    if (it == index_.end()) {
      Fail(InfeasibilityKind::kInvalidSequence, std::nullopt, std::nullopt,
           "installation_order[" + std::to_string(k) + "] names bar #" + std::to_string(id.value()) +
               ", which the cage does not have");
      continue;
    }
    if (pos[static_cast<std::size_t>(it->second)] >= 0) {
      Fail(InfeasibilityKind::kInvalidSequence, it->second, std::nullopt,
           Label(it->second) + " appears twice in the installation order (positions " +
               std::to_string(pos[static_cast<std::size_t>(it->second)]) + " and " + std::to_string(k) + ")");
      continue;
    }
    pos[static_cast<std::size_t>(it->second)] = static_cast<int>(order.size());
    order.push_back(it->second);
  }
  for (std::size_t i = 0; i < bars_.size(); ++i) {
    if (pos[i] < 0) {
      Fail(InfeasibilityKind::kInvalidSequence, static_cast<int>(i), std::nullopt,
           Label(static_cast<int>(i)) + " is missing from the installation order");
    }
  }
  // Ties per bar, in the bar's tie order (instructions) or file order.
  std::map<std::int64_t, const model::TiePoint*> tie_by_id;
  for (const model::TiePoint& t : supplied.ties) tie_by_id[t.id.value()] = &t;
  std::vector<std::vector<model::TiePoint>> ties(order.size());
  std::set<std::int64_t> listed;
  std::map<std::int64_t, std::vector<model::Release>> releases;
  for (const model::TieInstruction& ti : supplied.tie_instructions) {
    auto bi = index_.find(ti.bar.value());
    if (bi == index_.end() || pos[static_cast<std::size_t>(bi->second)] < 0) continue;
    releases[ti.bar.value()] = ti.releases;
    for (TieId id : ti.tie_order) {
      auto t = tie_by_id.find(id.value());
      if (t == tie_by_id.end()) {
        Fail(InfeasibilityKind::kInvalidSequence, bi->second, id,
             "the tie order of " + Label(bi->second) + " names tie #" + std::to_string(id.value()) +
                 ", which is not defined");
        continue;
      }
      listed.insert(id.value());
      ties[static_cast<std::size_t>(pos[static_cast<std::size_t>(bi->second)])].push_back(*t->second);
    }
  }
  for (const model::TiePoint& t : supplied.ties) {
    auto a = index_.find(t.bar_a.value()), b = index_.find(t.bar_b.value());
    if (a == index_.end() || b == index_.end()) {
      Fail(InfeasibilityKind::kInvalidSequence, std::nullopt, t.id,
           "tie #" + std::to_string(t.id.value()) + " joins a bar the cage does not have");
      continue;
    }
    const int pa = pos[static_cast<std::size_t>(a->second)], pb = pos[static_cast<std::size_t>(b->second)];
    if (pa < 0 || pb < 0) continue;
    if (pa > pb) {
      Fail(InfeasibilityKind::kInvalidSequence, b->second, t.id,
           "tie #" + std::to_string(t.id.value()) + " ties " + Label(b->second) + " in, but " + Label(b->second) +
               " is installed before " + Label(a->second) + " (positions " + std::to_string(pb) + " and " +
               std::to_string(pa) + ")");
    }
    if (!listed.count(t.id.value())) ties[static_cast<std::size_t>(pb)].push_back(t);
  }
  // Grips per bar.
  std::vector<std::vector<model::GripPoint>> grips(order.size());
  for (const model::GripPoint& gp : supplied.grips) {
    auto it = index_.find(gp.bar.value());
    if (it == index_.end() || pos[static_cast<std::size_t>(it->second)] < 0) continue;
    grips[static_cast<std::size_t>(pos[static_cast<std::size_t>(it->second)])].push_back(gp);
  }
  // Support and extraction, bar by bar in build order.
  out_.bars.resize(order.size());
  std::vector<char> present(bars_.size(), 0);
  for (std::size_t k = 0; k < order.size(); ++k) {
    if (stop_.stop_requested()) {
      Fail(InfeasibilityKind::kCancelled, std::nullopt, std::nullopt, "cancelled while checking the order");
      return;
    }
    const int i = order[k];
    const BarGeo& g = bars_[static_cast<std::size_t>(i)];
    BarSequenceReport& rep = out_.bars[k];
    rep.bar = g.bar->id;
    rep.label = g.bar->label();
    rep.position = static_cast<int>(k);
    rep.rests = g.rests;
    rep.rests_on = g.rests_on;
    rep.ties = static_cast<int>(ties[k].size());
    std::vector<char> before = present;
    if (!g.rests) {
      int crossing = 0;
      for (std::size_t c : g.crossings) {
        const model::Crossing& x = crossings_[c];
        const int other = index_.at((x.bar_a == g.bar->id ? x.bar_b : x.bar_a).value());
        if (present[static_cast<std::size_t>(other)]) ++crossing;
      }
      if (crossing < p_.min_ties_per_bar || rep.ties < p_.min_ties_per_bar) {
        std::ostringstream m;
        m << Label(i) << " is installed at position " << k << " before what carries it: it rests on "
          << "neither the table nor a support, crosses " << crossing << " bar(s) placed before it and "
          << "gets " << rep.ties << " tie(s) (needs " << p_.min_ties_per_bar << ")";
        Fail(InfeasibilityKind::kUnsupported, i, std::nullopt, m.str());
      }
    }
    const Extraction ex = Extract(i, before);
    if (!ex.ok) {
      std::ostringstream m;
      m << Label(i) << " cannot be installed at position " << k << ": with the bars before it in place, "
        << "the way from its place out of the cage is blocked (" << ex.message << ")";
      Fail(InfeasibilityKind::kExtractionBlocked, i, std::nullopt, m.str());
    }
    present[static_cast<std::size_t>(i)] = 1;
  }
  out_.stats.ties = static_cast<int>(supplied.ties.size());
  for (const auto& [id, rel] : releases) out_.stats.releases += static_cast<int>(rel.size());
  if (out_.infeasible.empty()) PlanInstructions(order, ties, grips, false, releases);
}

}  // namespace

SequenceResult GenerateSequence(const planning::PlanningScene& scene, const SequencerParams& params,
                                const planning::StopToken& stop) {
  const auto t0 = std::chrono::steady_clock::now();
  SequenceResult result;
  Sequencer s(scene, params, stop, result);
  s.Generate();
  result.stats.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return result;
}

SequenceResult CheckSequence(const planning::PlanningScene& scene, const model::SupplementaryData& supplied,
                             const SequencerParams& params, const planning::StopToken& stop) {
  const auto t0 = std::chrono::steady_clock::now();
  SequenceResult result;
  Sequencer s(scene, params, stop, result);
  s.Check(supplied);
  result.stats.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return result;
}

}  // namespace rebarcell::sequencing
