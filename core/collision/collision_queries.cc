#include "core/collision/collision_queries.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <tuple>

#include <fcl/geometry/shape/box.h>
#include <fcl/narrowphase/collision.h>
#include <fcl/narrowphase/distance.h>

#include "core/collision/narrowphase.h"
#include "core/collision/world_data.h"

namespace rebarcell::collision {

using internal::Aabb;
using internal::BarSeg;
using internal::BodyData;
using internal::Prim;
using internal::WorldData;

namespace {

// Probe boxes are padded like the BVH's boxes, so that pairs closer than kTouchDistanceM are
// always broadphase candidates.
constexpr double kAabbPadM = internal::kBvhPadM;

fcl::Transform3d BoxTransform(const Prim& p) {
  fcl::Transform3d tf = fcl::Transform3d::Identity();
  tf.linear() = p.R;
  tf.translation() = p.center;
  return tf;
}

struct PairResult {
  double d = std::numeric_limits<double>::infinity();
  Eigen::Vector3d pa = Eigen::Vector3d::Zero();
  Eigen::Vector3d pb = Eigen::Vector3d::Zero();
};

PairResult CapsuleBox(const Prim& a, const Prim& b, bool nominal) {
  const Eigen::Matrix3d Rt = b.R.transpose();
  const SegmentClosest cl =
      ClosestSegmentBox(Rt * (a.p0 - b.center), Rt * (a.p1 - b.center), nominal ? b.half_nominal : b.half);
  const double ra = nominal ? a.radius_nominal : a.radius;
  PairResult r;
  const Eigen::Vector3d ca = b.R * cl.c_a + b.center;
  const Eigen::Vector3d cb = b.R * cl.c_b + b.center;
  r.d = cl.distance_m - ra;
  const Eigen::Vector3d n = cl.distance_m > 0.0 ? Eigen::Vector3d((cb - ca) / cl.distance_m)
                                                : Eigen::Vector3d(Eigen::Vector3d::UnitZ());
  r.pa = ca + ra * n;
  r.pb = cb;
  return r;
}

// Signed distance of two prims. Box pairs: 0 when FCL's box-box test reports contact; otherwise
// FCL's GJK distance when `need_distance`, else +inf (not in contact).
PairResult Distance(const Prim& a, const Prim& b, bool nominal, bool need_distance) {
  PairResult r;
  if (!a.is_box && !b.is_box) {
    const SegmentClosest cl = ClosestSegmentSegment(a.p0, a.p1, b.p0, b.p1);
    const double ra = nominal ? a.radius_nominal : a.radius;
    const double rb = nominal ? b.radius_nominal : b.radius;
    r.d = cl.distance_m - ra - rb;
    const Eigen::Vector3d n = cl.distance_m > 0.0 ? Eigen::Vector3d((cl.c_b - cl.c_a) / cl.distance_m)
                                                  : Eigen::Vector3d(Eigen::Vector3d::UnitZ());
    r.pa = cl.c_a + ra * n;
    r.pb = cl.c_b - rb * n;
    return r;
  }
  if (!a.is_box && b.is_box) return CapsuleBox(a, b, nominal);
  if (a.is_box && !b.is_box) {
    PairResult s = CapsuleBox(b, a, nominal);
    std::swap(s.pa, s.pb);
    return s;
  }
  const fcl::Boxd ba(2.0 * (nominal ? a.half_nominal : a.half));
  const fcl::Boxd bb(2.0 * (nominal ? b.half_nominal : b.half));
  const fcl::Transform3d ta = BoxTransform(a);
  const fcl::Transform3d tb = BoxTransform(b);
  fcl::CollisionRequestd creq;
  fcl::CollisionResultd cres;
  if (fcl::collide(&ba, ta, &bb, tb, creq, cres) > 0) {
    r.d = 0.0;
    r.pa = r.pb = 0.5 * (a.center + b.center);
    return r;
  }
  if (need_distance) {
    fcl::DistanceRequestd dreq(true);
    fcl::DistanceResultd dres;
    r.d = std::max(0.0, fcl::distance(&ba, ta, &bb, tb, dreq, dres));
    r.pa = dres.nearest_points[0];
    r.pb = dres.nearest_points[1];
  }
  return r;
}

// A hit or candidate pair with the capsule indices that produced it (for deterministic
// tie-breaking: sub = bar capsule index, or -1).
struct Hit {
  BodyRef a;
  BodyRef b;
  std::pair<int, int> ka;  // RankKey of a and b: a's key < b's key
  std::pair<int, int> kb;
  int sub_a = -1;
  int sub_b = -1;
  PairResult r;
  double threshold = 0.0;
};

bool HitLess(const Hit& x, const Hit& y) {
  return std::tie(x.ka, x.kb, x.r.d, x.sub_a, x.sub_b) < std::tie(y.ka, y.kb, y.r.d, y.sub_a, y.sub_b);
}

// Order of bodies in a pair and in reports: moving cell bodies (robots, tools, gantries), then
// the held bar, then fixed cell bodies (structure, supports), then bars; by index within each.
std::pair<int, int> RankKey(const WorldData& w, const BodyRef& r) {
  switch (r.type) {
    case BodyRef::Type::kCellBody: return {w.bodies[r.index].frame != kCellFrame ? 0 : 2, r.index};
    case BodyRef::Type::kHeldBar: return {1, r.index};
    case BodyRef::Type::kBar: return {3, r.index};
  }
  return {4, r.index};
}

enum class Purpose { kCheck, kClearance };

}  // namespace

// Scratch of one thread's queries. The broadphase structure (WorldData::bvh) is immutable and
// lives in the world, shared by every context.
struct QueryContext::Impl {
  std::vector<geometry::RigidTransform> poses;
  // `poses` holds the frame poses of `poses_q` when poses_valid (joint-vector queries update
  // only the robots that moved: CellKinematics::UpdateFramePoses).
  Eigen::VectorXd poses_q;
  bool poses_valid = false;
  std::vector<Prim> moving;  // parallel to WorldData::moving_bodies
  // moving[k] was made from prepared_X[frame of slot k] (bit for bit) when prepared_valid: a
  // slot whose frame pose has the same bits keeps its prim.
  std::vector<geometry::RigidTransform> prepared_X;
  bool prepared_valid = false;
  std::vector<char> frame_changed;  // scratch of Prepare, per frame
  // Exact memo of the broadphase checker's state checks (Purpose::kCheck). pair_clean[i] (kept
  // as its complement, the bitset pair_dirty): the i-th pair of WorldData::moving_pairs gives
  // no hit with the current prims of its two slots.
  // group_clean[g]: group g of WorldData::moving_groups gives no hit against the fixed bodies
  // and the bars with its current prims and the query parts in `memo_*` (bars present,
  // supports present, the held bar, the tie). A prim that changes clears its pairs and group.
  std::vector<std::uint64_t> pair_dirty;  // bit i: !pair_clean[i]
  std::vector<char> group_clean;
  std::vector<std::vector<int>> pairs_of_slot;  // indices into moving_pairs
  std::vector<int> group_of_slot;
  bool memo_valid = false;
  BarMask memo_present;
  BarMask memo_supports;
  int memo_held_bar = -1;
  int memo_tie_a = -1;
  int memo_tie_b = -1;
  int memo_tie_robot = -1;
  // Broadphase candidates near a probe box: the items of the world's BVH that overlap `fat`,
  // the probe box grown by kFatBoxM when they were collected. A later probe whose box lies in
  // `fat` is answered from the list (Bvh::QueryAmong: the same visits in the same order).
  struct Candidates {
    bool valid = false;
    Aabb fat;
    std::vector<int> positions;
  };
  std::vector<Candidates> slot_candidates;   // per moving slot
  std::vector<Candidates> group_candidates;  // per group of WorldData::moving_groups
  std::vector<Candidates> held_candidates;   // per capsule of the held bar held_candidates_bar
  int held_candidates_bar = -1;
  std::vector<int> slot_of_body;
  // The held bar's capsules; when held_valid, those of bar held_key_bar at X_CellRebar
  // held_key_X (a state query with the same bar and pose bits keeps them).
  std::vector<Prim> held;
  bool held_valid = false;
  int held_key_bar = -1;
  geometry::RigidTransform held_key_X;
  std::vector<Aabb> moving_box;                 // moving[k].aabb, packed
  // Scratch of a state check: slots whose prim the last Prepare changed, and (group_box) the
  // union box of each group.
  std::vector<char> slot_changed;
  std::vector<int> group_changed;  // per group: how many of its slots changed
  // Per group: the bit set (as pair_dirty) of the pairs that have a slot of the group.
  std::vector<std::vector<std::uint64_t>> group_pair_mask;
  // Per two groups g1 < g2 with pairs between them: the bit set of those pairs.
  struct BetweenGroups {
    int g1 = 0;
    int g2 = 0;
    std::vector<std::uint64_t> mask;
  };
  std::vector<BetweenGroups> between_groups;
  std::vector<Aabb> group_box;
  std::vector<std::pair<int, int>> slot_pairs;  // WorldData::moving_pairs as slots
  std::vector<Hit> hits;
  std::vector<BarDistance> best_by_bar;
  std::vector<std::pair<int, int>> best_sub;  // capsule indices of best_by_bar entries
  std::vector<int> touched_bars;
};

namespace {

// One query run: rules, narrowphase and recording, shared by both checkers.
struct Run {
  Run(const WorldData& w_in, QueryContext::Impl& ctx_in, const StateQuery& q_in) : w(w_in), ctx(ctx_in), q(q_in) {}
  const WorldData& w;
  QueryContext::Impl& ctx;
  const StateQuery& q;
  Purpose purpose = Purpose::kCheck;
  ReportMode mode = ReportMode::kFirstCollision;
  double cutoff = 0.0;
  int held_bar = -1;
  int tie_a = -1;
  int tie_b = -1;
  int tie_robot = -1;
  bool with_robots = true;  // false: the held bar alone against bars and fixed structure
  bool stop = false;
  bool have_best = false;
  Hit best;

  bool Present(int bar) const { return bar != held_bar && q.present.test(bar); }
  // Fixed body f stands in the scene (every non-support; a support unless the query's support
  // mask leaves it out).
  bool FixedPresent(int f) const {
    const int s = w.fixed_support[f];
    return s < 0 || q.supports_present.size() == 0 || q.supports_present.test(s);
  }

  bool AllowedRobotBar(const BodyData& body, int bar, bool is_held) const {
    if (body.kind == BodyKind::kGripperJaw && is_held && q.held) {
      for (const int r : q.held->gripping_robots) {
        if (r == body.robot) return true;
      }
    }
    if (body.kind == BodyKind::kToolNose && body.robot == tie_robot && (bar == tie_a || bar == tie_b)) {
      return true;
    }
    return false;
  }

  void Consider(const Prim& pa, BodyRef ra, int sub_a, const Prim& pb, BodyRef rb, int sub_b, bool nominal,
                double threshold) {
    if (internal::SpheresApart(pa, pb, purpose == Purpose::kCheck ? threshold : threshold + cutoff)) return;
    Hit h;
    h.r = Distance(pa, pb, nominal, purpose == Purpose::kClearance);
    h.threshold = threshold;
    if (purpose == Purpose::kCheck) {
      if (!(h.r.d < threshold)) return;
    } else if (!(h.r.d - threshold <= cutoff)) {
      return;
    }
    h.a = ra;
    h.b = rb;
    h.ka = RankKey(w, ra);
    h.kb = RankKey(w, rb);
    h.sub_a = sub_a;
    h.sub_b = sub_b;
    if (h.kb < h.ka) {
      std::swap(h.a, h.b);
      std::swap(h.ka, h.kb);
      std::swap(h.sub_a, h.sub_b);
      std::swap(h.r.pa, h.r.pb);
    }
    if (purpose == Purpose::kCheck) {
      ctx.hits.push_back(h);
      if (mode == ReportMode::kFirstCollision) stop = true;
      return;
    }
    const double m = h.r.d - threshold;
    const double bm = best.r.d - best.threshold;
    if (!have_best ||
        std::tie(m, h.ka, h.kb, h.sub_a, h.sub_b) < std::tie(bm, best.ka, best.kb, best.sub_a, best.sub_b)) {
      best = h;
      have_best = true;
    }
  }

  static BodyRef Cell(int body) { return {BodyRef::Type::kCellBody, body}; }
  BodyRef Held() const { return {BodyRef::Type::kHeldBar, held_bar}; }
  static BodyRef Bar(int bar) { return {BodyRef::Type::kBar, bar}; }

  void MovingVsMoving(int sa, int sb) {
    Consider(ctx.moving[sa], Cell(w.moving_bodies[sa]), -1, ctx.moving[sb], Cell(w.moving_bodies[sb]), -1, false,
             kTouchDistanceM);
  }
  void MovingVsFixed(int slot, int f) {
    if (!FixedPresent(f)) return;
    Consider(ctx.moving[slot], Cell(w.moving_bodies[slot]), -1, w.fixed_prims[f], Cell(w.fixed_bodies[f]), -1,
             false, kTouchDistanceM);
  }
  void MovingVsSeg(int slot, int s) {
    const int bar = w.segs[s].bar;
    if (!Present(bar)) return;
    const BodyData& body = w.bodies[w.moving_bodies[slot]];
    if (AllowedRobotBar(body, bar, false)) return;
    Consider(ctx.moving[slot], Cell(w.moving_bodies[slot]), -1, w.seg_prims[s], Bar(bar), s, false,
             kTouchDistanceM);
  }
  void HeldVsMoving(int h, int slot) {
    const BodyData& body = w.bodies[w.moving_bodies[slot]];
    if (AllowedRobotBar(body, held_bar, true)) return;
    Consider(ctx.held[h], Held(), h, ctx.moving[slot], Cell(w.moving_bodies[slot]), -1, false, kTouchDistanceM);
  }
  void HeldVsFixed(int h, int f) {
    if (!FixedPresent(f)) return;
    const BodyKind k = w.bodies[w.fixed_bodies[f]].kind;
    if (k == BodyKind::kSupport || k == BodyKind::kFixture) {
      Consider(ctx.held[h], Held(), h, w.fixed_prims[f], Cell(w.fixed_bodies[f]), -1, true,
               -w.options.contact_tolerance_m);
    } else {
      Consider(ctx.held[h], Held(), h, w.fixed_prims[f], Cell(w.fixed_bodies[f]), -1, false, kTouchDistanceM);
    }
  }
  void HeldVsSeg(int h, int s) {
    const int bar = w.segs[s].bar;
    if (!Present(bar)) return;
    if (w.IsCrossingPair(held_bar, bar)) {
      Consider(ctx.held[h], Held(), h, w.seg_prims[s], Bar(bar), s, true, -w.options.contact_tolerance_m);
    } else {
      Consider(ctx.held[h], Held(), h, w.seg_prims[s], Bar(bar), s, false, kTouchDistanceM);
    }
  }
};

// Broadphase callback data: which source prim is probing.
struct ProbeData {
  Run* run = nullptr;
  int num_fixed = 0;
  enum class Source { kMoving, kHeld, kBarDistance, kAny } source = Source::kMoving;
  bool any = false;  // kAny: set when the probe overlaps any fixed body or bar capsule
  int index = 0;
  // kBarDistance
  int bar = -1;
  const BarMask* present = nullptr;
  double cutoff = 0.0;
  QueryContext::Impl* ctx = nullptr;
  const WorldData* w = nullptr;
};

void UpdateBarDistance(QueryContext::Impl& ctx, const WorldData& w, const Prim& a, int sub_a, int s, double cutoff) {
  const int c = w.segs[s].bar;
  const Prim& b = w.seg_prims[s];
  if (internal::SpheresApart(a, b, cutoff)) return;  // farther than the cut-off: never reported
  const SegmentClosest cl = ClosestSegmentSegment(a.p0, a.p1, b.p0, b.p1);
  const double d = cl.distance_m - a.radius_nominal - b.radius_nominal;
  BarDistance& e = ctx.best_by_bar[c];
  if (e.neighbour >= 0) {
    const auto& [sa, sb] = ctx.best_sub[c];
    if (std::tie(d, sub_a, s) >= std::tie(e.distance_m, sa, sb)) return;
  } else {
    ctx.touched_bars.push_back(c);
  }
  e.neighbour = c;
  e.neighbour_id = w.bars[c].id;
  e.distance_m = d;
  Eigen::Vector3d n = cl.c_a - cl.c_b;  // from the neighbour to the bar
  if (cl.distance_m > 0.0) {
    n /= cl.distance_m;
  } else {
    n = (a.p1 - a.p0).cross(b.p1 - b.p0);
    n = n.norm() > 0.0 ? Eigen::Vector3d(n.normalized()) : Eigen::Vector3d(Eigen::Vector3d::UnitZ());
  }
  e.direction_Cell = n;
  e.p_bar_Cell = cl.c_a - a.radius_nominal * n;
  e.p_neighbour_Cell = cl.c_b + b.radius_nominal * n;
  ctx.best_sub[c] = {sub_a, s};
}

// One broadphase candidate: item idx of the world's BVH (a fixed body, then bar capsules).
// Returns true to stop the query.
bool Visit(ProbeData* p, int idx) {
  switch (p->source) {
    case ProbeData::Source::kAny:
      p->any = true;
      return true;
    case ProbeData::Source::kMoving:
      if (idx < p->num_fixed) {
        p->run->MovingVsFixed(p->index, idx);
      } else {
        p->run->MovingVsSeg(p->index, idx - p->num_fixed);
      }
      return p->run->stop;
    case ProbeData::Source::kHeld:
      if (idx < p->num_fixed) {
        p->run->HeldVsFixed(p->index, idx);
      } else {
        p->run->HeldVsSeg(p->index, idx - p->num_fixed);
      }
      return p->run->stop;
    case ProbeData::Source::kBarDistance: {
      if (idx < p->num_fixed) return false;
      const int s = idx - p->num_fixed;
      const int c = p->w->segs[s].bar;
      if (c == p->bar || !p->present->test(c)) return false;
      UpdateBarDistance(*p->ctx, *p->w, p->ctx->held[p->index], p->w->bars[p->bar].first_seg + p->index, s,
                        p->cutoff);
      return false;
    }
  }
  return false;
}

// Every candidate of the world's BVH whose box overlaps `box`, in the tree's order, until one
// asks to stop.
void Probe(const WorldData& w, const Aabb& box, ProbeData& pd) {
  w.bvh.Query(box, [&pd](int idx) { return Visit(&pd, idx); });
}

// Margin by which a probe box is grown when its candidates are collected: consecutive states of
// a motion check move bodies by millimetres, so one list serves many probes.
constexpr double kFatBoxM = 0.03;

bool Contains(const Aabb& outer, const Aabb& inner) {
  return (outer.lo.array() <= inner.lo.array()).all() && (inner.hi.array() <= outer.hi.array()).all();
}

// Probe(w, box, pd) answered from (and refreshing) the candidate list `c`: the same visits.
void ProbeNear(const WorldData& w, QueryContext::Impl::Candidates& c, const Aabb& box, ProbeData& pd) {
  if (!c.valid || !Contains(c.fat, box)) {
    c.valid = false;
    c.fat = box.Inflated(kFatBoxM);
    c.positions.clear();
    w.bvh.Collect(c.fat, &c.positions);
    c.valid = true;
  }
  w.bvh.QueryAmong(c.positions, box, [&pd](int idx) { return Visit(&pd, idx); });
}

void CheckWorldMatches(const CollisionWorld& world, const QueryContext& context) {
  if (&world.data() != &context.world().data()) {
    throw std::logic_error("collision query: the context was made for another world");
  }
}

void CheckMask(const CollisionWorld& world, const BarMask& mask) {
  if (mask.size() != world.num_bars()) {
    throw std::logic_error("collision query: bar mask has " + std::to_string(mask.size()) +
                           " bars, the world has " + std::to_string(world.num_bars()));
  }
}

void CheckSupportMask(const CollisionWorld& world, const BarMask& mask) {
  if (mask.size() != 0 && mask.size() != world.num_supports()) {
    throw std::logic_error("collision query: support mask has " + std::to_string(mask.size()) +
                           " supports, the world has " + std::to_string(world.num_supports()));
  }
}

int ResolveBar(const CollisionWorld& world, model::RebarId id, const char* what) {
  const int b = world.bar_index(id);
  if (b < 0) {
    throw std::invalid_argument(std::string("collision query: ") + what + " bar id " +
                                std::to_string(id.value()) + " is not in the cage");
  }
  return b;
}

// True when the two poses are the same bit for bit (as memcmp of their twelve doubles, inlined).
bool SameBits(const geometry::RigidTransform& a, const geometry::RigidTransform& b) {
  const double* ra = a.rotation().data();
  const double* rb = b.rotation().data();
  const double* pa = a.translation().data();
  const double* pb = b.translation().data();
  std::uint64_t diff = 0;
  for (int i = 0; i < 9; ++i) diff |= std::bit_cast<std::uint64_t>(ra[i]) ^ std::bit_cast<std::uint64_t>(rb[i]);
  for (int i = 0; i < 3; ++i) diff |= std::bit_cast<std::uint64_t>(pa[i]) ^ std::bit_cast<std::uint64_t>(pb[i]);
  return diff == 0;
}

// Poses the moving bodies and the held bar, resolves the query's bars.
void Prepare(const CollisionWorld& world, QueryContext::Impl& ctx, const std::vector<geometry::RigidTransform>& X,
             const StateQuery& query, Run* run) {
  const WorldData& w = world.data();
  CheckMask(world, query.present);
  CheckSupportMask(world, query.supports_present);
  if (!run->with_robots) {
    if (!query.held || query.held->carrier_robot >= 0) {
      throw std::logic_error("collision query: a bar-alone check needs a bar fixed in the cell");
    }
  } else if (static_cast<int>(X.size()) != world.num_frames()) {
    throw std::logic_error("collision query: expected " + std::to_string(world.num_frames()) +
                           " frame poses, got " + std::to_string(X.size()));
  }
  if (run->with_robots) {
    // Only bodies whose frame pose changed (bitwise) since the last Prepare get a new prim: the
    // same pose gives the same prim, so the memo of their pairs and groups stays exact.
    const std::size_t nf = X.size();
    const bool all = !ctx.prepared_valid || ctx.prepared_X.size() != nf;
    ctx.frame_changed.assign(nf, 1);
    if (all) {
      ctx.prepared_X = X;
    } else {
      for (std::size_t f = 0; f < nf; ++f) {
        if (SameBits(X[f], ctx.prepared_X[f])) {
          ctx.frame_changed[f] = 0;
        } else {
          ctx.prepared_X[f] = X[f];
        }
      }
    }
    ctx.prepared_valid = true;
    std::fill(ctx.group_changed.begin(), ctx.group_changed.end(), 0);
    for (std::size_t k = 0; k < w.moving_bodies.size(); ++k) {
      const BodyData& b = w.bodies[w.moving_bodies[k]];
      ctx.slot_changed[k] = ctx.frame_changed[b.frame];
      if (!ctx.frame_changed[b.frame]) continue;
      ++ctx.group_changed[ctx.group_of_slot[k]];
      const geometry::RigidTransform& X_CellF = X[b.frame];
      if (b.is_box) {
        const geometry::RigidTransform X_CellBox = X_CellF * b.X_FrameBox;
        internal::SetBoxPrim(&ctx.moving[k], X_CellBox.rotation(), X_CellBox.translation(), b.half, b.half_nominal);
      } else {
        internal::SetCapsulePrim(&ctx.moving[k], X_CellF * b.p0, X_CellF * b.p1, b.radius, b.radius_nominal);
      }
      ctx.moving_box[k] = ctx.moving[k].aabb;
      ctx.group_clean[ctx.group_of_slot[k]] = 0;
    }
    // The pairs of changed slots are no longer known clean: a whole group at once (one word
    // mask) when all its slots changed, else slot by slot.
    for (std::size_t g = 0; g < w.moving_groups.size(); ++g) {
      if (ctx.group_changed[g] == 0) continue;
      if (ctx.group_changed[g] == static_cast<int>(w.moving_groups[g].size())) {
        const std::vector<std::uint64_t>& mask = ctx.group_pair_mask[g];
        for (std::size_t i = 0; i < mask.size(); ++i) ctx.pair_dirty[i] |= mask[i];
        continue;
      }
      for (const int k : w.moving_groups[g]) {
        if (!ctx.slot_changed[k]) continue;
        for (const int p : ctx.pairs_of_slot[k]) ctx.pair_dirty[p >> 6] |= std::uint64_t{1} << (p & 63);
      }
    }
  }
  if (!query.held) {
    ctx.held.clear();
    ctx.held_valid = false;
  } else {
    const HeldBar& hb = *query.held;
    run->held_bar = ResolveBar(world, hb.bar, "held");
    geometry::RigidTransform X_CellRebar = hb.X_CellRebar;
    if (hb.carrier_robot >= 0) {
      if (hb.carrier_robot >= static_cast<int>(w.cell.tcp_frame.size()) ||
          w.cell.tcp_frame[hb.carrier_robot] == kCellFrame) {
        throw std::logic_error("collision query: robot " + std::to_string(hb.carrier_robot + 1) +
                               " carries the held bar but has no TCP frame");
      }
      X_CellRebar = X[w.cell.tcp_frame[hb.carrier_robot]] * hb.X_TcpRebar;
    }
    // The same bar at the same pose (bitwise) keeps its capsules.
    if (!ctx.held_valid || ctx.held_key_bar != run->held_bar || !SameBits(X_CellRebar, ctx.held_key_X)) {
      ctx.held_valid = false;
      ctx.held.clear();
      const internal::BarData& bar = w.bars[run->held_bar];
      for (int s = bar.first_seg; s < bar.first_seg + bar.num_segs; ++s) {
        const BarSeg& seg = w.segs[s];
        ctx.held.push_back(internal::MakeCapsulePrim(X_CellRebar * seg.p0_Rebar, X_CellRebar * seg.p1_Rebar,
                                                     seg.radius, seg.radius_nominal));
      }
      ctx.held_key_bar = run->held_bar;
      ctx.held_key_X = X_CellRebar;
      ctx.held_valid = true;
    }
  }
  if (query.tie) {
    run->tie_a = ResolveBar(world, query.tie->bar_a, "tie");
    run->tie_b = ResolveBar(world, query.tie->bar_b, "tie");
    run->tie_robot = query.tie->robot;
  }
}

// Runs every checked pair through `run`, with the context's checker.
void Enumerate(const CollisionWorld& world, QueryContext& context, Run& run) {
  const WorldData& w = world.data();
  QueryContext::Impl& ctx = context.impl();
  const int nm = run.with_robots ? static_cast<int>(w.moving_bodies.size()) : 0;
  const int nh = static_cast<int>(ctx.held.size());
  const int nf = static_cast<int>(w.fixed_bodies.size());
  const int ns = static_cast<int>(w.segs.size());
  const double pad = kAabbPadM + (run.purpose == Purpose::kClearance ? run.cutoff : 0.0);

  if (context.kind() == CheckerKind::kBruteForce) {
    for (int a = 0; a < nm && !run.stop; ++a) {
      for (int b = a + 1; b < nm && !run.stop; ++b) {
        if (w.MovingPairChecked(w.moving_bodies[a], w.moving_bodies[b])) run.MovingVsMoving(a, b);
      }
    }
    for (int h = 0; h < nh && !run.stop; ++h) {
      for (int k = 0; k < nm && !run.stop; ++k) run.HeldVsMoving(h, k);
    }
    for (int k = 0; k < nm && !run.stop; ++k) {
      for (int f = 0; f < nf && !run.stop; ++f) run.MovingVsFixed(k, f);
      for (int s = 0; s < ns && !run.stop; ++s) run.MovingVsSeg(k, s);
    }
    for (int h = 0; h < nh && !run.stop; ++h) {
      for (int f = 0; f < nf && !run.stop; ++f) run.HeldVsFixed(h, f);
      for (int s = 0; s < ns && !run.stop; ++s) run.HeldVsSeg(h, s);
    }
    return;
  }

  // Without branches (the same six comparisons): most tests in the loops below are misses.
  auto overlap = [pad](const Aabb& x, const Aabb& y) {
    return static_cast<bool>((x.lo.x() - pad <= y.hi.x()) & (y.lo.x() - pad <= x.hi.x()) &
                             (x.lo.y() - pad <= y.hi.y()) & (y.lo.y() - pad <= x.hi.y()) &
                             (x.lo.z() - pad <= y.hi.z()) & (y.lo.z() - pad <= x.hi.z()));
  };
  // The memo (see QueryContext::Impl) answers for pairs and groups whose prims did not change
  // since they were found clean: skipping them changes neither the hits nor their order.
  const bool memo = run.purpose == Purpose::kCheck && nm > 0;
  if (memo) {
    const int tie_a = run.tie_a, tie_b = run.tie_b, tie_robot = run.tie_robot;
    if (!ctx.memo_valid || ctx.memo_held_bar != run.held_bar || ctx.memo_tie_a != tie_a ||
        ctx.memo_tie_b != tie_b || ctx.memo_tie_robot != tie_robot || !(ctx.memo_present == run.q.present) ||
        !(ctx.memo_supports == run.q.supports_present)) {
      std::fill(ctx.group_clean.begin(), ctx.group_clean.end(), 0);
      ctx.memo_present = run.q.present;
      ctx.memo_supports = run.q.supports_present;
      ctx.memo_held_bar = run.held_bar;
      ctx.memo_tie_a = tie_a;
      ctx.memo_tie_b = tie_b;
      ctx.memo_tie_robot = tie_robot;
      ctx.memo_valid = true;
    }
  }
  // Union boxes of the groups (a body's box lies in its group's union).
  const int num_groups = nm == 0 ? 0 : static_cast<int>(w.moving_groups.size());
  for (int g = 0; g < num_groups; ++g) {
    const std::vector<int>& group = w.moving_groups[g];
    Aabb u = ctx.moving_box[group.front()];
    for (const int k : group) {
      u.lo = u.lo.cwiseMin(ctx.moving_box[k].lo);
      u.hi = u.hi.cwiseMax(ctx.moving_box[k].hi);
    }
    ctx.group_box[g] = u;
  }
  // Checks moving pair p; true when the query stops. A pair found clean is remembered (memo).
  auto moving_pair = [&](int p) {
    const auto [a, b] = ctx.slot_pairs[p];
    if (overlap(ctx.moving_box[a], ctx.moving_box[b])) {
      const std::size_t hits_before = ctx.hits.size();
      run.MovingVsMoving(a, b);
      if (run.stop) return true;
      if (ctx.hits.size() != hits_before) return false;
    }
    if (memo) ctx.pair_dirty[p >> 6] &= ~(std::uint64_t{1} << (p & 63));
    return false;
  };
  if (memo) {
    // Two groups whose union boxes are apart: every pair between them is apart, so the pair
    // loop would find each without a hit and mark it clean. Marked clean here at once, word by
    // word; the loop below then visits only the other pairs, in the same order, and finds the
    // same hits. (This replaced a per-slot test against every group's union box, whose cost
    // exceeded the box tests it saved once the group pairs are taken out like this.)
    for (const QueryContext::Impl::BetweenGroups& bg : ctx.between_groups) {
      if (ctx.group_changed[bg.g1] == 0 && ctx.group_changed[bg.g2] == 0) continue;
      if (overlap(ctx.group_box[bg.g1], ctx.group_box[bg.g2])) continue;
      for (std::size_t i = 0; i < bg.mask.size(); ++i) ctx.pair_dirty[i] &= ~bg.mask[i];
    }
  }
  if (memo) {
    // The pairs not known clean, in index order.
    for (std::size_t word = 0; word < ctx.pair_dirty.size(); ++word) {
      for (std::uint64_t bits = ctx.pair_dirty[word]; bits != 0; bits &= bits - 1) {
        if (moving_pair(static_cast<int>(word * 64) + std::countr_zero(bits))) return;
      }
    }
  } else {
    const int num_pairs = nm == 0 ? 0 : static_cast<int>(w.moving_pairs.size());
    for (int p = 0; p < num_pairs; ++p) {
      if (moving_pair(p)) return;
    }
  }
  // The held bar's capsules against the moving bodies, capsule by capsule, slot by slot. A
  // capsule whose box misses a group's union box misses every body of that group, so the
  // group's slots are skipped without their box tests (a bent bar has dozens of capsules);
  // the remaining pairs are tested in the same order.
  if (nh > 0 && nm > 0) {
    Aabb held_union = ctx.held[0].aabb.Inflated(pad);
    for (int h = 1; h < nh; ++h) {
      const Aabb box = ctx.held[h].aabb.Inflated(pad);
      held_union.lo = held_union.lo.cwiseMin(box.lo);
      held_union.hi = held_union.hi.cwiseMax(box.hi);
    }
    std::uint64_t near_held = 0;  // groups whose union box the held bar's union box overlaps
    const bool few_groups = num_groups <= 64;
    for (int g = 0; g < num_groups && few_groups; ++g) {
      if (overlap(held_union, ctx.group_box[g])) near_held |= std::uint64_t{1} << g;
    }
    for (int h = 0; h < nh && (near_held != 0 || !few_groups); ++h) {
      const Aabb box = ctx.held[h].aabb.Inflated(pad);
      std::uint64_t near = 0;
      for (std::uint64_t bits = near_held; bits != 0; bits &= bits - 1) {
        const int g = std::countr_zero(bits);
        if (overlap(box, ctx.group_box[g])) near |= std::uint64_t{1} << g;
      }
      if (few_groups && near == 0) continue;
      for (int k = 0; k < nm; ++k) {
        if (few_groups && !((near >> ctx.group_of_slot[k]) & 1u)) continue;
        if (!overlap(box, ctx.moving_box[k])) continue;
        run.HeldVsMoving(h, k);
        if (run.stop) return;
      }
    }
  }
  ProbeData pd;
  pd.run = &run;
  pd.num_fixed = nf;
  // Moving bodies in groups (one robot's arm and tool; its gantry): one probe with the group's
  // AABB first, and the bodies one by one only when that probe meets anything fixed.
  for (int g = 0; g < num_groups; ++g) {
    if (memo && ctx.group_clean[g]) continue;
    const std::vector<int>& group = w.moving_groups[g];
    const std::size_t hits_before = ctx.hits.size();
    const Aabb& u = ctx.group_box[g];
    pd.source = ProbeData::Source::kAny;
    pd.any = false;
    ProbeNear(w, ctx.group_candidates[g], u.Inflated(pad), pd);
    if (pd.any) {
      pd.source = ProbeData::Source::kMoving;
      for (const int k : group) {
        pd.index = k;
        ProbeNear(w, ctx.slot_candidates[k], ctx.moving_box[k].Inflated(pad), pd);
        if (run.stop) return;
      }
    }
    if (memo && ctx.hits.size() == hits_before) ctx.group_clean[g] = 1;
  }
  pd.source = ProbeData::Source::kHeld;
  if (ctx.held_candidates_bar != run.held_bar || static_cast<int>(ctx.held_candidates.size()) != nh) {
    ctx.held_candidates.assign(nh, {});
    ctx.held_candidates_bar = run.held_bar;
  }
  for (int h = 0; h < nh; ++h) {
    pd.index = h;
    ProbeNear(w, ctx.held_candidates[h], ctx.held[h].aabb.Inflated(pad), pd);
    if (run.stop) return;
  }
}

std::string RefName(const CollisionWorld& world, const BodyRef& r) {
  switch (r.type) {
    case BodyRef::Type::kCellBody: return world.body_name(r.index);
    case BodyRef::Type::kHeldBar: return "held " + world.bar_label(r.index);
    case BodyRef::Type::kBar: return world.bar_label(r.index);
  }
  return "?";
}

CollisionPair ToPair(const CollisionWorld& world, const Hit& h) {
  CollisionPair p;
  p.a = h.a;
  p.b = h.b;
  p.description = RefName(world, h.a) + " vs " + RefName(world, h.b);
  p.distance_m = h.r.d;
  p.p_a_Cell = h.r.pa;
  p.p_b_Cell = h.r.pb;
  return p;
}

std::string Num(double x) {
  char buf[40];
  std::snprintf(buf, sizeof(buf), "%.17g", x);
  return buf;
}

std::string PoseText(const geometry::RigidTransform& X) {
  const Eigen::Vector4d q = X.quaternion_wxyz();
  const Eigen::Vector3d& p = X.translation();
  return "{xyz_m [" + Num(p.x()) + ", " + Num(p.y()) + ", " + Num(p.z()) + "], wxyz [" + Num(q[0]) + ", " +
         Num(q[1]) + ", " + Num(q[2]) + ", " + Num(q[3]) + "]}";
}

std::string QueryText(const CollisionWorld& world, const StateQuery& query) {
  std::string s;
  if (query.held) {
    const HeldBar& h = *query.held;
    const int b = world.bar_index(h.bar);
    s += "; held " + (b >= 0 ? world.bar_label(b) : "bar id " + std::to_string(h.bar.value()));
    if (h.carrier_robot >= 0) {
      s += " at robot " + std::to_string(h.carrier_robot + 1) + " TCP X_TcpRebar " + PoseText(h.X_TcpRebar);
    } else {
      s += " X_CellRebar " + PoseText(h.X_CellRebar);
    }
    s += " gripped by robots [";
    for (std::size_t i = 0; i < h.gripping_robots.size(); ++i) {
      s += (i ? ", " : "") + std::to_string(h.gripping_robots[i] + 1);
    }
    s += "]";
  }
  if (query.tie) {
    s += "; tie bars ids " + std::to_string(query.tie->bar_a.value()) + ", " +
         std::to_string(query.tie->bar_b.value()) + " by robot " + std::to_string(query.tie->robot + 1);
  }
  if (query.present.size() == world.num_bars()) {
    s += "; bars present " + std::to_string(query.present.count()) + "/" + std::to_string(world.num_bars());
    if (query.present.count() < world.num_bars()) {
      s += ", absent ids [";
      bool first = true;
      for (int b = 0; b < world.num_bars(); ++b) {
        if (query.present.test(b)) continue;
        s += (first ? "" : ", ") + std::to_string(world.bar_id(b).value());
        first = false;
      }
      s += "]";
    }
  }
  if (query.supports_present.size() == world.num_supports() &&
      query.supports_present.count() < world.num_supports()) {
    s += "; supports present " + std::to_string(query.supports_present.count()) + "/" +
         std::to_string(world.num_supports()) + ", absent [";
    bool first = true;
    for (int i = 0; i < world.num_supports(); ++i) {
      if (query.supports_present.test(i)) continue;
      s += (first ? "" : ", ") + std::to_string(i);
      first = false;
    }
    s += "]";
  }
  return s;
}

std::string PosesText(const CollisionWorld& world, const std::vector<geometry::RigidTransform>& X,
                      const StateQuery& query) {
  std::string s = "frame poses [";
  for (std::size_t i = 0; i < X.size(); ++i) s += (i ? ", " : "") + PoseText(X[i]);
  return s + "]" + QueryText(world, query);
}

CollisionReport Finish(const CollisionWorld& world, QueryContext::Impl& ctx, ReportMode mode) {
  CollisionReport report;
  if (ctx.hits.empty()) return report;
  report.valid = false;
  if (mode == ReportMode::kAllCollisions) {
    std::sort(ctx.hits.begin(), ctx.hits.end(), HitLess);
    for (std::size_t i = 0; i < ctx.hits.size(); ++i) {
      if (i > 0 && ctx.hits[i].ka == ctx.hits[i - 1].ka && ctx.hits[i].kb == ctx.hits[i - 1].kb) continue;
      report.collisions.push_back(ToPair(world, ctx.hits[i]));
    }
  } else {
    report.collisions.push_back(ToPair(world, ctx.hits.front()));
  }
  return report;
}

CollisionReport CheckPreparedPoses(const CollisionWorld& world, QueryContext& context,
                                   const std::vector<geometry::RigidTransform>& X, const StateQuery& query,
                                   ReportMode mode) {
  QueryContext::Impl& ctx = context.impl();
  Run run(world.data(), ctx, query);
  run.purpose = Purpose::kCheck;
  run.mode = mode;
  Prepare(world, ctx, X, query, &run);
  ctx.hits.clear();
  Enumerate(world, context, run);
  return Finish(world, ctx, mode);
}

// ctx.poses = the frame poses of q, recomputing only what changed since the last state.
void PoseState(const CollisionWorld& world, QueryContext::Impl& ctx, const JointVector& q) {
  const CellKinematics& kin = *world.kinematics();
  const bool update = ctx.poses_valid && ctx.poses_q.size() == q.size();
  ctx.poses_valid = false;
  if (update) {
    kin.UpdateFramePoses(q, ctx.poses_q, &ctx.poses);
  } else {
    kin.ComputeFramePoses(q, &ctx.poses);
  }
  ctx.poses_q = q;
  ctx.poses_valid = true;
}

void ValidateQ(const CollisionWorld& world, const JointVector& q) {
  const CellKinematics* k = world.kinematics();
  if (k == nullptr) throw std::logic_error("collision query: the world has no kinematics; use CheckPoses");
  if (q.size() != k->num_joints()) {
    throw std::logic_error("collision query: expected " + std::to_string(k->num_joints()) + " joints, got " +
                           std::to_string(q.size()));
  }
  if (!q.allFinite()) throw std::logic_error("collision query: the joint vector has a NaN or infinity");
}

Clearance ClearanceOfPoses(const CollisionWorld& world, QueryContext& context,
                           const std::vector<geometry::RigidTransform>& X, const StateQuery& query, double cutoff_m) {
  if (!(cutoff_m >= 0.0) || !std::isfinite(cutoff_m)) {
    throw std::logic_error("collision query: clearance cutoff must be finite and >= 0");
  }
  QueryContext::Impl& ctx = context.impl();
  Run run(world.data(), ctx, query);
  run.purpose = Purpose::kClearance;
  run.cutoff = cutoff_m;
  Prepare(world, ctx, X, query, &run);
  Enumerate(world, context, run);
  Clearance c;
  c.clearance_m = cutoff_m;
  if (run.have_best) {
    c.found = true;
    c.clearance_m = run.best.r.d - run.best.threshold;
    c.pair = ToPair(world, run.best);
  }
  return c;
}

}  // namespace

HeldBar HeldBar::InCell(model::RebarId bar, const geometry::RigidTransform& X_CellRebar,
                        std::vector<int> gripping_robots) {
  HeldBar h;
  h.bar = bar;
  h.carrier_robot = -1;
  h.X_CellRebar = X_CellRebar;
  h.gripping_robots = std::move(gripping_robots);
  return h;
}

HeldBar HeldBar::AtTcp(model::RebarId bar, int carrier_robot, const geometry::RigidTransform& X_TcpRebar,
                       std::vector<int> gripping_robots) {
  HeldBar h;
  h.bar = bar;
  h.carrier_robot = carrier_robot;
  h.X_TcpRebar = X_TcpRebar;
  h.gripping_robots = std::move(gripping_robots);
  return h;
}

std::string CollisionReport::Describe() const {
  if (valid) return "valid";
  std::string s = "collision: ";
  for (std::size_t i = 0; i < collisions.size(); ++i) {
    s += (i ? "; " : "") + collisions[i].description + " (distance " + Num(collisions[i].distance_m) + " m)";
  }
  if (!state.empty()) s += " at " + state;
  return s;
}

QueryContext::QueryContext(const CollisionWorld& world, CheckerKind kind)
    : world_(world), kind_(kind), impl_(std::make_unique<Impl>()) {
  const WorldData& w = world.data();
  Impl& c = *impl_;
  c.moving.resize(w.moving_bodies.size());
  c.slot_of_body.assign(w.bodies.size(), -1);
  for (std::size_t k = 0; k < w.moving_bodies.size(); ++k) c.slot_of_body[w.moving_bodies[k]] = static_cast<int>(k);
  c.best_by_bar.resize(w.bars.size());
  c.best_sub.resize(w.bars.size());
  c.poses.resize(w.cell.frames.size());
  c.pair_dirty.assign((w.moving_pairs.size() + 63) / 64, 0);
  for (std::size_t p = 0; p < w.moving_pairs.size(); ++p) c.pair_dirty[p >> 6] |= std::uint64_t{1} << (p & 63);
  c.group_clean.assign(w.moving_groups.size(), 0);
  c.slot_candidates.resize(w.moving_bodies.size());
  c.group_candidates.resize(w.moving_groups.size());
  c.pairs_of_slot.resize(w.moving_bodies.size());
  c.moving_box.resize(w.moving_bodies.size());
  c.slot_changed.assign(w.moving_bodies.size(), 1);
  c.group_box.resize(w.moving_groups.size());
  for (const auto& [i, j] : w.moving_pairs) c.slot_pairs.emplace_back(c.slot_of_body[i], c.slot_of_body[j]);
  for (std::size_t p = 0; p < w.moving_pairs.size(); ++p) {
    c.pairs_of_slot[c.slot_of_body[w.moving_pairs[p].first]].push_back(static_cast<int>(p));
    c.pairs_of_slot[c.slot_of_body[w.moving_pairs[p].second]].push_back(static_cast<int>(p));
  }
  c.group_of_slot.assign(w.moving_bodies.size(), 0);
  for (std::size_t g = 0; g < w.moving_groups.size(); ++g) {
    for (const int k : w.moving_groups[g]) c.group_of_slot[k] = static_cast<int>(g);
  }
  c.group_changed.assign(w.moving_groups.size(), 0);
  c.group_pair_mask.assign(w.moving_groups.size(), std::vector<std::uint64_t>(c.pair_dirty.size(), 0));
  for (std::size_t p = 0; p < c.slot_pairs.size(); ++p) {
    for (const int k : {c.slot_pairs[p].first, c.slot_pairs[p].second}) {
      c.group_pair_mask[c.group_of_slot[k]][p >> 6] |= std::uint64_t{1} << (p & 63);
    }
  }
  const int ng = static_cast<int>(w.moving_groups.size());
  for (int g1 = 0; g1 < ng; ++g1) {
    for (int g2 = g1 + 1; g2 < ng; ++g2) {
      QueryContext::Impl::BetweenGroups bg{g1, g2, std::vector<std::uint64_t>(c.pair_dirty.size(), 0)};
      bool any = false;
      for (std::size_t p = 0; p < c.slot_pairs.size(); ++p) {
        const int ga = c.group_of_slot[c.slot_pairs[p].first], gb = c.group_of_slot[c.slot_pairs[p].second];
        if ((ga == g1 && gb == g2) || (ga == g2 && gb == g1)) {
          bg.mask[p >> 6] |= std::uint64_t{1} << (p & 63);
          any = true;
        }
      }
      if (any) c.between_groups.push_back(std::move(bg));
    }
  }
}

QueryContext::~QueryContext() = default;
QueryContext::QueryContext(QueryContext&&) noexcept = default;
QueryContext& QueryContext::operator=(QueryContext&&) noexcept = default;

CollisionReport CheckPoses(const CollisionWorld& world, QueryContext& context,
                           const std::vector<geometry::RigidTransform>& X_CellFrame, const StateQuery& query,
                           ReportMode mode) {
  CheckWorldMatches(world, context);
  CollisionReport r = CheckPreparedPoses(world, context, X_CellFrame, query, mode);
  if (!r.valid) r.state = PosesText(world, X_CellFrame, query);
  return r;
}

CollisionReport CheckBarPose(const CollisionWorld& world, QueryContext& context, model::RebarId bar,
                             const geometry::RigidTransform& X_CellRebar, const BarMask& present, ReportMode mode) {
  return CheckBarPose(world, context, bar, X_CellRebar, present, BarMask(), mode);
}

CollisionReport CheckBarPose(const CollisionWorld& world, QueryContext& context, model::RebarId bar,
                             const geometry::RigidTransform& X_CellRebar, const BarMask& present,
                             const BarMask& supports_present, ReportMode mode) {
  CheckWorldMatches(world, context);
  const StateQuery query{present, HeldBar::InCell(bar, X_CellRebar, {}), {}, supports_present};
  QueryContext::Impl& ctx = context.impl();
  Run run(world.data(), ctx, query);
  run.purpose = Purpose::kCheck;
  run.mode = mode;
  run.with_robots = false;
  Prepare(world, ctx, ctx.poses, query, &run);
  ctx.hits.clear();
  Enumerate(world, context, run);
  CollisionReport r = Finish(world, ctx, mode);
  if (!r.valid) r.state = "bar alone" + QueryText(world, query);
  return r;
}

CollisionReport CheckState(const CollisionWorld& world, QueryContext& context, const JointVector& q,
                           const StateQuery& query, ReportMode mode) {
  CheckWorldMatches(world, context);
  ValidateQ(world, q);
  QueryContext::Impl& ctx = context.impl();
  PoseState(world, ctx, q);
  CollisionReport r = CheckPreparedPoses(world, context, ctx.poses, query, mode);
  if (!r.valid) r.state = DescribeState(world, q, query);
  return r;
}

bool IsStateValid(const CollisionWorld& world, QueryContext& context, const JointVector& q,
                  const StateQuery& query) {
  CheckWorldMatches(world, context);
  ValidateQ(world, q);
  QueryContext::Impl& ctx = context.impl();
  PoseState(world, ctx, q);
  return CheckPreparedPoses(world, context, ctx.poses, query, ReportMode::kFirstCollision).valid;
}

Clearance StateClearance(const CollisionWorld& world, QueryContext& context, const JointVector& q,
                         const StateQuery& query, double cutoff_m) {
  CheckWorldMatches(world, context);
  ValidateQ(world, q);
  QueryContext::Impl& ctx = context.impl();
  PoseState(world, ctx, q);
  return ClearanceOfPoses(world, context, ctx.poses, query, cutoff_m);
}

Clearance PosesClearance(const CollisionWorld& world, QueryContext& context,
                         const std::vector<geometry::RigidTransform>& X_CellFrame, const StateQuery& query,
                         double cutoff_m) {
  CheckWorldMatches(world, context);
  return ClearanceOfPoses(world, context, X_CellFrame, query, cutoff_m);
}

std::vector<BarDistance> BarNeighbourDistances(const CollisionWorld& world, QueryContext& context,
                                               model::RebarId bar_id, const geometry::RigidTransform& X_CellRebar,
                                               const BarMask& present, double cutoff_m) {
  CheckWorldMatches(world, context);
  CheckMask(world, present);
  if (!(cutoff_m >= 0.0) || !std::isfinite(cutoff_m)) {
    throw std::logic_error("collision query: distance cutoff must be finite and >= 0");
  }
  const WorldData& w = world.data();
  QueryContext::Impl& ctx = context.impl();
  const int bar = ResolveBar(world, bar_id, "distance query");
  const internal::BarData& bd = w.bars[bar];
  ctx.held_valid = false;  // these capsules have nominal radii: not a held bar of a state query
  ctx.held.clear();
  for (int s = bd.first_seg; s < bd.first_seg + bd.num_segs; ++s) {
    const BarSeg& seg = w.segs[s];
    // Nominal radius in both slots: distances between bars are between nominal surfaces.
    ctx.held.push_back(internal::MakeCapsulePrim(X_CellRebar * seg.p0_Rebar, X_CellRebar * seg.p1_Rebar,
                                                 seg.radius_nominal, seg.radius_nominal));
  }
  for (const int c : ctx.touched_bars) ctx.best_by_bar[c].neighbour = -1;
  ctx.touched_bars.clear();
  const int nh = static_cast<int>(ctx.held.size());
  if (context.kind() == CheckerKind::kBruteForce) {
    for (int h = 0; h < nh; ++h) {
      for (int s = 0; s < static_cast<int>(w.segs.size()); ++s) {
        const int c = w.segs[s].bar;
        if (c == bar || !present.test(c)) continue;
        UpdateBarDistance(ctx, w, ctx.held[h], bd.first_seg + h, s, cutoff_m);
      }
    }
  } else {
    ProbeData pd;
      pd.num_fixed = static_cast<int>(w.fixed_bodies.size());
    pd.source = ProbeData::Source::kBarDistance;
    pd.bar = bar;
    pd.present = &present;
    pd.cutoff = cutoff_m;
    pd.ctx = &ctx;
    pd.w = &w;
    for (int h = 0; h < nh; ++h) {
      pd.index = h;
      // The static AABBs are of the inflated bars, which contain the nominal ones.
      Probe(w, ctx.held[h].aabb.Inflated(cutoff_m + kAabbPadM), pd);
    }
  }
  std::vector<BarDistance> out;
  std::sort(ctx.touched_bars.begin(), ctx.touched_bars.end());
  for (const int c : ctx.touched_bars) {
    if (ctx.best_by_bar[c].distance_m <= cutoff_m) out.push_back(ctx.best_by_bar[c]);
  }
  return out;
}

MotionCheck CheckMotion(const CollisionWorld& world, QueryContext& context, const JointVector& q_from,
                        const JointVector& q_to, const StateQuery& query, const MotionOptions& options) {
  CheckWorldMatches(world, context);
  ValidateQ(world, q_from);
  ValidateQ(world, q_to);
  if (!(options.max_point_step_m > 0.0) || !(options.max_joint_step_rad > 0.0)) {
    throw std::logic_error("collision query: motion resolution must be > 0");
  }
  const CellKinematics& kin = *world.kinematics();
  std::vector<double> payload;
  if (query.held && query.held->carrier_robot >= 0) {
    const int b = ResolveBar(world, query.held->bar, "held");
    payload.assign(static_cast<std::size_t>(query.held->carrier_robot) + 1, 0.0);
    payload[query.held->carrier_robot] =
        query.held->X_TcpRebar.translation().norm() + world.data().bars[b].max_extent_from_origin;
  }
  MotionCheck m;
  m.travel_bound_m = kin.PointTravelBound(q_from, q_to, payload);
  const double by_travel = std::ceil(m.travel_bound_m / options.max_point_step_m);
  const double by_joint = std::ceil(kin.MaxRevoluteChange(q_from, q_to) / options.max_joint_step_rad);
  const double steps = std::max({1.0, by_travel, by_joint});
  if (!(steps < 1e8)) throw std::logic_error("collision query: motion segment needs more than 1e8 steps");
  m.num_steps = static_cast<int>(steps);
  QueryContext::Impl& ctx = context.impl();
  Eigen::VectorXd q(q_from.size());
  for (int i = 0; i <= m.num_steps; ++i) {
    const double t = static_cast<double>(i) / m.num_steps;
    q = q_from + t * (q_to - q_from);
    if (i == m.num_steps) q = q_to;
    PoseState(world, ctx, q);
    CollisionReport r = CheckPreparedPoses(world, context, ctx.poses, query, ReportMode::kFirstCollision);
    if (!r.valid) {
      r.state = DescribeState(world, q, query);
      m.valid = false;
      m.first_invalid_step = i;
      m.t_first_invalid = t;
      m.q_first_invalid = q;
      m.report = std::move(r);
      return m;
    }
  }
  return m;
}

std::string DescribeState(const CollisionWorld& world, const JointVector& q, const StateQuery& query) {
  std::string s = "q [";
  for (Eigen::Index i = 0; i < q.size(); ++i) s += (i ? ", " : "") + Num(q[i]);
  return s + "]" + QueryText(world, query);
}

}  // namespace rebarcell::collision
