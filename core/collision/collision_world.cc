#include "core/collision/collision_world.h"

#include <algorithm>
#include <bit>
#include <map>
#include <cmath>
#include <set>
#include <sstream>
#include <stdexcept>

#include "core/collision/narrowphase.h"
#include "core/collision/world_data.h"

namespace rebarcell::collision {

const char* ToString(BodyKind kind) {
  switch (kind) {
    case BodyKind::kRobotBase: return "robot_base";
    case BodyKind::kRobotLink: return "robot_link";
    case BodyKind::kGripperBody: return "gripper_body";
    case BodyKind::kGripperJaw: return "gripper_jaw";
    case BodyKind::kToolBody: return "tool_body";
    case BodyKind::kToolNose: return "tool_nose";
    case BodyKind::kGantryBridge: return "gantry_bridge";
    case BodyKind::kGantryRam: return "gantry_ram";
    case BodyKind::kTable: return "table";
    case BodyKind::kFixture: return "fixture";
    case BodyKind::kSupport: return "support";
    case BodyKind::kStructure: return "structure";
    case BodyKind::kBar: return "bar";
    case BodyKind::kHeldBar: return "held_bar";
  }
  return "unknown";
}

BarMask::BarMask(int num_bars, bool present)
    : size_(num_bars), words_(static_cast<std::size_t>((num_bars + 63) / 64), 0) {
  if (num_bars < 0) throw std::logic_error("BarMask: negative size");
  if (present) {
    for (int i = 0; i < num_bars; ++i) set(i, true);
  }
}

void BarMask::set(int bar, bool present) {
  if (bar < 0 || bar >= size_) {
    throw std::logic_error("BarMask::set: bar index " + std::to_string(bar) + " out of range [0, " +
                           std::to_string(size_) + ")");
  }
  const std::uint64_t bit = std::uint64_t{1} << (bar & 63);
  if (present) {
    words_[bar >> 6] |= bit;
  } else {
    words_[bar >> 6] &= ~bit;
  }
}

int BarMask::count() const {
  int n = 0;
  for (const std::uint64_t w : words_) n += std::popcount(w);
  return n;
}

namespace internal {

Prim MakeCapsulePrim(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1, double radius,
                     double radius_nominal) {
  Prim p;
  SetCapsulePrim(&p, p0, p1, radius, radius_nominal);
  return p;
}

Prim MakeBoxPrim(const Eigen::Matrix3d& R, const Eigen::Vector3d& center, const Eigen::Vector3d& half,
                 const Eigen::Vector3d& half_nominal) {
  Prim p;
  SetBoxPrim(&p, R, center, half, half_nominal);
  return p;
}

void Bvh::Build(const std::vector<Aabb>& boxes) {
  nodes_.clear();
  items_.clear();
  if (boxes.empty()) return;
  std::vector<int> order(boxes.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
  nodes_.reserve(2 * boxes.size());
  items_.reserve(boxes.size());
  nodes_.emplace_back();
  BuildInto(order, boxes, 0, static_cast<int>(order.size()), 0);
}

// Fills nodes_[index] with the subtree of order[begin, end).
void Bvh::BuildInto(std::vector<int>& order, const std::vector<Aabb>& boxes, int begin, int end, int index) {
  Eigen::Vector3d lo = boxes[order[begin]].lo, hi = boxes[order[begin]].hi;
  Eigen::Vector3d clo = 0.5 * (lo + hi), chi = clo;
  for (int i = begin; i < end; ++i) {
    const Aabb& b = boxes[order[i]];
    lo = lo.cwiseMin(b.lo);
    hi = hi.cwiseMax(b.hi);
    const Eigen::Vector3d c = 0.5 * (b.lo + b.hi);
    clo = clo.cwiseMin(c);
    chi = chi.cwiseMax(c);
  }
  for (int k = 0; k < 3; ++k) {
    nodes_[index].lo[k] = lo[k];
    nodes_[index].hi[k] = hi[k];
  }
  constexpr int kLeafSize = 4;
  if (end - begin <= kLeafSize) {
    nodes_[index].first = static_cast<int>(items_.size());
    nodes_[index].count = end - begin;
    for (int i = begin; i < end; ++i) {
      Node item;
      const Aabb& b = boxes[order[i]];
      for (int k = 0; k < 3; ++k) {
        item.lo[k] = b.lo[k];
        item.hi[k] = b.hi[k];
      }
      item.first = order[i];
      items_.push_back(item);
    }
    return;
  }
  // Median split along the longest axis of the centres (ties by item index: deterministic).
  int axis = 0;
  const Eigen::Vector3d ext = chi - clo;
  if (ext.y() > ext[axis]) axis = 1;
  if (ext.z() > ext[axis]) axis = 2;
  const int mid = begin + (end - begin) / 2;
  std::nth_element(order.begin() + begin, order.begin() + mid, order.begin() + end, [&](int a, int b) {
    const double ca = boxes[a].lo[axis] + boxes[a].hi[axis];
    const double cb = boxes[b].lo[axis] + boxes[b].hi[axis];
    return ca < cb || (ca == cb && a < b);
  });
  const int left = static_cast<int>(nodes_.size());
  nodes_[index].first = left;
  nodes_[index].count = 0;
  nodes_.emplace_back();
  nodes_.emplace_back();
  BuildInto(order, boxes, begin, mid, left);
  BuildInto(order, boxes, mid, end, left + 1);
}

bool WorldData::MovingPairChecked(int a, int b) const {
  const BodyData& A = bodies[a];
  const BodyData& B = bodies[b];
  if (A.frame == kCellFrame || B.frame == kCellFrame) return false;
  if (A.frame == B.frame) return false;
  if (A.robot >= 0 && A.robot == B.robot) {
    for (const auto& [f, g] : cell.skipped_frame_pairs) {
      if ((f == A.frame && g == B.frame) || (f == B.frame && g == A.frame)) return false;
    }
    for (const auto& [i, j] : cell.skipped_body_pairs) {
      if ((i == a && j == b) || (i == b && j == a)) return false;
    }
  }
  return true;
}

bool WorldData::IsCrossingPair(int bar_a, int bar_b) const {
  const std::vector<int>& p = bars[bar_a].crossing_partners;
  return std::binary_search(p.begin(), p.end(), bar_b);
}

}  // namespace internal

namespace {

using internal::BarData;
using internal::BarSeg;
using internal::BodyData;
using internal::Prim;
using internal::WorldData;

bool IsRobotKind(BodyKind k) {
  switch (k) {
    case BodyKind::kRobotBase:
    case BodyKind::kRobotLink:
    case BodyKind::kGripperBody:
    case BodyKind::kGripperJaw:
    case BodyKind::kToolBody:
    case BodyKind::kToolNose:
    case BodyKind::kGantryBridge:
    case BodyKind::kGantryRam:
      return true;
    default:
      return false;
  }
}

bool Finite(const Eigen::Vector3d& v) { return v.allFinite(); }

double PointSegmentDistance(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                            const Eigen::Vector3d& b) {
  return ClosestSegmentSegment(p, p, a, b).distance_m;
}

// Builds the capsule chain of one bar in its Rebar frame.
void AddBarChain(const model::Rebar& bar, int bar_index, const WorldOptions& options,
                 std::vector<BarSeg>* segs) {
  geometry::SampledCurve curve;
  try {
    curve = geometry::SampleCenterline(bar.centerline_Rebar, options.chord_error_m);
  } catch (const std::exception& e) {
    throw std::invalid_argument("collision world: bar " + bar.label() + ": centreline: " + e.what());
  }
  if (curve.points.size() < 2) {
    throw std::invalid_argument("collision world: bar " + bar.label() + ": centreline has no length");
  }
  const auto& v = bar.centerline_Rebar.vertices;
  double scale = 1.0;
  for (const auto& p : v) scale = std::max(scale, p.cwiseAbs().maxCoeff());
  const double on_leg_tol = 1e-9 * scale;
  auto on_same_leg = [&](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    for (std::size_t k = 0; k + 1 < v.size(); ++k) {
      if (PointSegmentDistance(a, v[k], v[k + 1]) <= on_leg_tol &&
          PointSegmentDistance(b, v[k], v[k + 1]) <= on_leg_tol) {
        return true;
      }
    }
    return false;
  };
  const double r = bar.diameter_m / 2.0;
  for (std::size_t i = 0; i + 1 < curve.points.size(); ++i) {
    const Eigen::Vector3d& a = curve.points[i];
    const Eigen::Vector3d& b = curve.points[i + 1];
    // A chord of a bend arc lies inside the arc by at most the chord error: widen it so the
    // chain still encloses the bar.
    const double radius_nominal = r + (on_same_leg(a, b) ? 0.0 : options.chord_error_m);
    // Long straight stretches are cut into pieces of at most max_capsule_length_m: the union of
    // the pieces is the same capsule, but short pieces give the broadphase tight boxes.
    const int pieces = std::max(1, static_cast<int>(std::ceil((b - a).norm() / options.max_capsule_length_m)));
    for (int k = 0; k < pieces; ++k) {
      BarSeg s;
      s.bar = bar_index;
      s.p0_Rebar = a + (b - a) * (static_cast<double>(k) / pieces);
      s.p1_Rebar = k + 1 == pieces ? b : Eigen::Vector3d(a + (b - a) * (static_cast<double>(k + 1) / pieces));
      s.radius_nominal = radius_nominal;
      s.radius = radius_nominal + options.bar_margin_m;
      segs->push_back(s);
    }
  }
}

void ComputeCrossingPartners(WorldData* w) {
  const double gap = w->options.crossing_gap_m;
  const int n = static_cast<int>(w->segs.size());
  std::vector<internal::Aabb> boxes(n);
  std::vector<int> order(n);
  for (int i = 0; i < n; ++i) {
    const Prim& p = w->seg_prims[i];
    boxes[i].lo = p.p0.cwiseMin(p.p1).array() - (p.radius_nominal + gap / 2 + 1e-9);
    boxes[i].hi = p.p0.cwiseMax(p.p1).array() + (p.radius_nominal + gap / 2 + 1e-9);
    order[i] = i;
  }
  std::sort(order.begin(), order.end(), [&](int a, int b) {
    return boxes[a].lo.x() < boxes[b].lo.x() || (boxes[a].lo.x() == boxes[b].lo.x() && a < b);
  });
  std::vector<std::set<int>> partners(w->bars.size());
  for (int ii = 0; ii < n; ++ii) {
    const int i = order[ii];
    for (int jj = ii + 1; jj < n; ++jj) {
      const int j = order[jj];
      if (boxes[j].lo.x() > boxes[i].hi.x()) break;
      const int bi = w->segs[i].bar;
      const int bj = w->segs[j].bar;
      if (bi == bj || !boxes[i].Overlaps(boxes[j])) continue;
      const Prim& a = w->seg_prims[i];
      const Prim& b = w->seg_prims[j];
      const double d =
          ClosestSegmentSegment(a.p0, a.p1, b.p0, b.p1).distance_m - a.radius_nominal - b.radius_nominal;
      if (d <= gap) {
        partners[bi].insert(bj);
        partners[bj].insert(bi);
      }
    }
  }
  for (std::size_t b = 0; b < w->bars.size(); ++b) {
    w->bars[b].crossing_partners.assign(partners[b].begin(), partners[b].end());
  }
}

}  // namespace

CollisionWorld::CollisionWorld(CellCollisionGeometry cell, std::shared_ptr<const CellKinematics> kinematics,
                               const model::Cage& cage, const geometry::RigidTransform& X_CellCage,
                               const WorldOptions& options) {
  auto w = std::make_shared<WorldData>();
  const WorldOptions& o = options;
  for (const double m : {o.bar_margin_m, o.robot_margin_m, o.structure_margin_m, o.contact_tolerance_m,
                         o.crossing_gap_m}) {
    if (!(m >= 0.0) || !std::isfinite(m)) {
      throw std::invalid_argument("collision world: margins and tolerances must be finite and >= 0");
    }
  }
  if (!(o.chord_error_m > 0.0)) throw std::invalid_argument("collision world: chord_error_m must be > 0");
  if (!(o.max_capsule_length_m > 0.0)) {
    throw std::invalid_argument("collision world: max_capsule_length_m must be > 0");
  }
  w->options = options;
  w->kinematics = std::move(kinematics);
  w->X_CellCage = X_CellCage;
  const int num_frames = static_cast<int>(cell.frames.size());

  // Cell bodies.
  for (std::size_t i = 0; i < cell.bodies.size(); ++i) {
    const BodySpec& spec = cell.bodies[i];
    const std::string where = "collision world: body " + std::to_string(i) + " (" + spec.name + ")";
    if (spec.frame != kCellFrame && (spec.frame < 0 || spec.frame >= num_frames)) {
      throw std::invalid_argument(where + ": unknown frame " + std::to_string(spec.frame));
    }
    if (spec.kind == BodyKind::kBar || spec.kind == BodyKind::kHeldBar) {
      throw std::invalid_argument(where + ": bars come from the cage, not from the cell");
    }
    BodyData b;
    b.kind = spec.kind;
    b.robot = spec.robot;
    b.frame = spec.frame;
    b.name = spec.robot >= 0 ? "robot " + std::to_string(spec.robot + 1) + " " + spec.name : spec.name;
    const double margin = IsRobotKind(spec.kind) ? o.robot_margin_m : o.structure_margin_m;
    if (const auto* c = std::get_if<CapsuleShape>(&spec.shape)) {
      if (!(c->radius_m >= 0.0) || !Finite(c->p0) || !Finite(c->p1)) {
        throw std::invalid_argument(where + ": capsule radius must be >= 0 and points finite");
      }
      b.is_box = false;
      b.p0 = c->p0;
      b.p1 = c->p1;
      b.radius_nominal = c->radius_m;
      b.radius = c->radius_m + margin;
    } else {
      const auto& box = std::get<BoxShape>(spec.shape);
      if (!(box.size_m.array() >= 0.0).all() || !Finite(box.size_m)) {
        throw std::invalid_argument(where + ": box size must be finite and >= 0");
      }
      b.is_box = true;
      b.X_FrameBox = box.X_FrameBox;
      b.half_nominal = box.size_m / 2.0;
      b.half = b.half_nominal.array() + margin;
    }
    const int index = static_cast<int>(w->bodies.size());
    w->bodies.push_back(std::move(b));
    if (spec.frame == kCellFrame) {
      w->fixed_bodies.push_back(index);
    } else {
      w->moving_bodies.push_back(index);
    }
  }
  for (const auto& [f, g] : cell.skipped_frame_pairs) {
    if (f < 0 || f >= num_frames || g < 0 || g >= num_frames) {
      throw std::invalid_argument("collision world: skipped frame pair (" + std::to_string(f) + ", " +
                                  std::to_string(g) + ") names an unknown frame");
    }
  }
  for (const auto& [i, j] : cell.skipped_body_pairs) {
    if (i < 0 || j < 0 || i >= static_cast<int>(cell.bodies.size()) || j >= static_cast<int>(cell.bodies.size())) {
      throw std::invalid_argument("collision world: skipped body pair (" + std::to_string(i) + ", " +
                                  std::to_string(j) + ") names an unknown body");
    }
  }
  for (const FrameIndex f : cell.tcp_frame) {
    if (f != kCellFrame && (f < 0 || f >= num_frames)) {
      throw std::invalid_argument("collision world: tcp frame " + std::to_string(f) + " is unknown");
    }
  }
  w->cell = std::move(cell);

  // Cage supports: fixed boxes.
  w->fixed_support.assign(w->fixed_bodies.size(), -1);
  for (const model::Support& s : cage.supports) {
    if (!(s.size_m.array() >= 0.0).all() || !Finite(s.size_m)) {
      throw std::invalid_argument("collision world: support " + s.name + ": size must be finite and >= 0");
    }
    BodyData b;
    b.kind = BodyKind::kSupport;
    b.name = "support " + s.name;
    b.is_box = true;
    b.X_FrameBox = X_CellCage * s.X_CageSupport;
    b.half_nominal = s.size_m / 2.0;
    b.half = b.half_nominal.array() + o.structure_margin_m;
    w->fixed_bodies.push_back(static_cast<int>(w->bodies.size()));
    w->fixed_support.push_back(w->num_supports++);
    w->bodies.push_back(std::move(b));
  }
  for (const int i : w->fixed_bodies) {
    const BodyData& b = w->bodies[i];
    if (b.is_box) {
      w->fixed_prims.push_back(internal::MakeBoxPrim(b.X_FrameBox.rotation(), b.X_FrameBox.translation(),
                                                     b.half, b.half_nominal));
    } else {
      w->fixed_prims.push_back(internal::MakeCapsulePrim(b.p0, b.p1, b.radius, b.radius_nominal));
    }
  }
  {
    std::map<std::pair<int, bool>, std::vector<int>> groups;
    for (std::size_t k = 0; k < w->moving_bodies.size(); ++k) {
      const BodyData& b = w->bodies[w->moving_bodies[k]];
      const bool gantry = b.kind == BodyKind::kGantryBridge || b.kind == BodyKind::kGantryRam;
      groups[{b.robot, gantry}].push_back(static_cast<int>(k));
    }
    for (auto& [key, slots] : groups) w->moving_groups.push_back(std::move(slots));
  }
  for (std::size_t a = 0; a < w->moving_bodies.size(); ++a) {
    for (std::size_t b = a + 1; b < w->moving_bodies.size(); ++b) {
      if (w->MovingPairChecked(w->moving_bodies[a], w->moving_bodies[b])) {
        w->moving_pairs.emplace_back(w->moving_bodies[a], w->moving_bodies[b]);
      }
    }
  }

  // Bars.
  for (const model::Rebar& bar : cage.bars) {
    if (!(bar.diameter_m > 0.0) || !std::isfinite(bar.diameter_m)) {
      throw std::invalid_argument("collision world: bar " + bar.label() + ": diameter must be > 0");
    }
    if (!w->bar_index.emplace(bar.id.value(), static_cast<int>(w->bars.size())).second) {
      throw std::invalid_argument("collision world: bar " + bar.label() + ": duplicate id " +
                                  std::to_string(bar.id.value()));
    }
    BarData d;
    d.id = bar.id;
    d.label = "bar " + bar.label();
    d.radius_nominal = bar.diameter_m / 2.0;
    d.X_CellRebar = X_CellCage * bar.X_CageRebar;
    d.first_seg = static_cast<int>(w->segs.size());
    AddBarChain(bar, static_cast<int>(w->bars.size()), o, &w->segs);
    d.num_segs = static_cast<int>(w->segs.size()) - d.first_seg;
    for (int s = d.first_seg; s < d.first_seg + d.num_segs; ++s) {
      const BarSeg& seg = w->segs[s];
      d.max_extent_from_origin = std::max(
          d.max_extent_from_origin, std::max(seg.p0_Rebar.norm(), seg.p1_Rebar.norm()) + seg.radius);
      w->seg_prims.push_back(internal::MakeCapsulePrim(d.X_CellRebar * seg.p0_Rebar,
                                                       d.X_CellRebar * seg.p1_Rebar, seg.radius,
                                                       seg.radius_nominal));
    }
    w->bars.push_back(std::move(d));
  }
  ComputeCrossingPartners(w.get());
  {
    std::vector<internal::Aabb> boxes;
    boxes.reserve(w->fixed_prims.size() + w->seg_prims.size());
    for (const Prim& p : w->fixed_prims) boxes.push_back(p.aabb.Inflated(internal::kBvhPadM));
    for (const Prim& p : w->seg_prims) boxes.push_back(p.aabb.Inflated(internal::kBvhPadM));
    w->bvh.Build(boxes);
  }
  data_ = std::move(w);
}

const WorldOptions& CollisionWorld::options() const { return data_->options; }
const CellCollisionGeometry& CollisionWorld::cell() const { return data_->cell; }
const CellKinematics* CollisionWorld::kinematics() const { return data_->kinematics.get(); }
const geometry::RigidTransform& CollisionWorld::X_CellCage() const { return data_->X_CellCage; }
int CollisionWorld::num_frames() const { return static_cast<int>(data_->cell.frames.size()); }
int CollisionWorld::num_bodies() const { return static_cast<int>(data_->bodies.size()); }
const std::string& CollisionWorld::body_name(int body) const { return data_->bodies.at(body).name; }
BodyKind CollisionWorld::body_kind(int body) const { return data_->bodies.at(body).kind; }
int CollisionWorld::body_robot(int body) const { return data_->bodies.at(body).robot; }
int CollisionWorld::num_supports() const { return data_->num_supports; }
int CollisionWorld::support_body(int support) const {
  if (support < 0 || support >= data_->num_supports) return -1;
  for (std::size_t f = 0; f < data_->fixed_support.size(); ++f) {
    if (data_->fixed_support[f] == support) return data_->fixed_bodies[f];
  }
  return -1;
}
int CollisionWorld::num_bars() const { return static_cast<int>(data_->bars.size()); }
int CollisionWorld::num_bar_capsules() const { return static_cast<int>(data_->segs.size()); }
int CollisionWorld::bar_index(model::RebarId id) const {
  const auto it = data_->bar_index.find(id.value());
  return it == data_->bar_index.end() ? -1 : it->second;
}
model::RebarId CollisionWorld::bar_id(int bar) const { return data_->bars.at(bar).id; }
const std::string& CollisionWorld::bar_label(int bar) const { return data_->bars.at(bar).label; }
const geometry::RigidTransform& CollisionWorld::X_CellRebar(int bar) const {
  return data_->bars.at(bar).X_CellRebar;
}
const std::vector<int>& CollisionWorld::crossing_partners(int bar) const {
  return data_->bars.at(bar).crossing_partners;
}

}  // namespace rebarcell::collision
