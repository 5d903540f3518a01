#pragma once
// Internal: the data of a CollisionWorld, shared by the world and the query implementation.
// Not API: include collision_world.h instead. No FCL here.

#include <algorithm>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "core/collision/collision_world.h"

namespace rebarcell::collision::internal {

struct Aabb {
  Eigen::Vector3d lo = Eigen::Vector3d::Zero();
  Eigen::Vector3d hi = Eigen::Vector3d::Zero();
  bool Overlaps(const Aabb& o) const {
    return (lo.array() <= o.hi.array()).all() && (o.lo.array() <= hi.array()).all();
  }
  Aabb Inflated(double d) const { return {lo.array() - d, hi.array() + d}; }
};

// A primitive placed in the cell frame: a capsule (segment p0-p1, radius) or a box.
struct Prim {
  bool is_box = false;
  Eigen::Vector3d p0 = Eigen::Vector3d::Zero();
  Eigen::Vector3d p1 = Eigen::Vector3d::Zero();
  double radius = 0.0;          // inflated
  double radius_nominal = 0.0;  // without margin
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();  // box axes in the cell
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  Eigen::Vector3d half = Eigen::Vector3d::Zero();          // inflated half extents
  Eigen::Vector3d half_nominal = Eigen::Vector3d::Zero();  // without margin
  Aabb aabb;                                                // of the inflated shape
  Eigen::Vector3d sphere_center = Eigen::Vector3d::Zero();  // bounding sphere of the inflated shape
  double sphere_radius = 0.0;
};

// True when the bounding spheres prove the two shapes farther apart than `limit` (so their
// distance, inflated or nominal, exceeds `limit`): an exact early-out of the narrowphase.
inline bool SpheresApart(const Prim& a, const Prim& b, double limit) {
  const double reach = a.sphere_radius + b.sphere_radius + limit;
  return reach < 0.0 || (a.sphere_center - b.sphere_center).squaredNorm() > reach * reach;
}

// Every AABB in the world's BVH is padded by this, so that pairs closer than kTouchDistanceM are
// always broadphase candidates.
inline constexpr double kBvhPadM = 1e-6;

// A cell body with its margin applied, in its frame's coordinates.
struct BodyData {
  std::string name;  // full name for reports
  BodyKind kind = BodyKind::kStructure;
  int robot = -1;
  FrameIndex frame = kCellFrame;
  bool is_box = false;
  Eigen::Vector3d p0 = Eigen::Vector3d::Zero();  // capsule, frame coordinates
  Eigen::Vector3d p1 = Eigen::Vector3d::Zero();
  double radius = 0.0;
  double radius_nominal = 0.0;
  geometry::RigidTransform X_FrameBox;  // box
  Eigen::Vector3d half = Eigen::Vector3d::Zero();
  Eigen::Vector3d half_nominal = Eigen::Vector3d::Zero();
};

struct BarData {
  model::RebarId id;
  std::string label;  // "bar A-17"
  double radius_nominal = 0.0;
  geometry::RigidTransform X_CellRebar;
  int first_seg = 0;
  int num_segs = 0;
  std::vector<int> crossing_partners;  // sorted bar indices
  double max_extent_from_origin = 0.0;  // max |p_Rebar| + radius over its capsules
};

// One capsule of a bar's chain, in the bar's Rebar frame.
struct BarSeg {
  int bar = 0;
  Eigen::Vector3d p0_Rebar = Eigen::Vector3d::Zero();
  Eigen::Vector3d p1_Rebar = Eigen::Vector3d::Zero();
  double radius_nominal = 0.0;  // d/2, plus the chord error on bend arcs
  double radius = 0.0;          // radius_nominal + bar margin
};

// A static bounding-volume hierarchy (binary AABB tree) over boxes given once, built by median
// splits; immutable after Build, so one tree is shared by every thread. Replaces FCL's dynamic
// AABB tree for the world's fixed bodies and bar capsules: the same candidate pairs (inclusive
// AABB overlap), no virtual calls, no per-context copy. Item i is the i-th box given to Build.
class Bvh {
 public:
  void Build(const std::vector<Aabb>& boxes);
  bool empty() const { return nodes_.empty(); }

  // Calls visit(item) for every item whose box overlaps `box` (faces touching count), until
  // visit returns true; returns true when it did. The order is fixed by the tree.
  template <typename Visit>
  bool Query(const Aabb& box, Visit&& visit) const {
    if (nodes_.empty()) return false;
    const Box b{{box.lo.x(), box.lo.y(), box.lo.z()}, {box.hi.x(), box.hi.y(), box.hi.z()}};
    const Node* nodes = nodes_.data();
    const Node* items = items_.data();
    int stack[64];
    int top = 0;
    stack[top++] = 0;
    while (top > 0) {
      const Node& n = nodes[stack[--top]];
      if (!Overlap(n, b)) continue;
      if (n.count > 0) {
        for (int k = n.first; k < n.first + n.count; ++k) {
          const Node& leaf = items[k];
          if (Overlap(leaf, b) && visit(leaf.first)) return true;
        }
      } else {
        stack[top++] = n.first + 1;
        stack[top++] = n.first;
      }
    }
    return false;
  }

  // Appends to *positions the leaf-order position of every item whose box overlaps `box`,
  // ascending (the order in which Query visits them).
  void Collect(const Aabb& box, std::vector<int>* positions) const {
    if (nodes_.empty()) return;
    const Box b{{box.lo.x(), box.lo.y(), box.lo.z()}, {box.hi.x(), box.hi.y(), box.hi.z()}};
    const Node* nodes = nodes_.data();
    const Node* items = items_.data();
    int stack[64];
    int top = 0;
    stack[top++] = 0;
    while (top > 0) {
      const Node& n = nodes[stack[--top]];
      if (!Overlap(n, b)) continue;
      if (n.count > 0) {
        for (int k = n.first; k < n.first + n.count; ++k) {
          if (Overlap(items[k], b)) positions->push_back(k);
        }
      } else {
        stack[top++] = n.first + 1;
        stack[top++] = n.first;
      }
    }
  }

  // Query(box, visit) answered from `positions`, the result of Collect(fat, ...) for a box
  // `fat` that contains `box`: every item overlapping `box` overlaps `fat`, and a node's box
  // contains its items' boxes, so this makes the same visit calls in the same order.
  template <typename Visit>
  bool QueryAmong(const std::vector<int>& positions, const Aabb& box, Visit&& visit) const {
    const Box b{{box.lo.x(), box.lo.y(), box.lo.z()}, {box.hi.x(), box.hi.y(), box.hi.z()}};
    const Node* items = items_.data();
    for (const int k : positions) {
      const Node& leaf = items[k];
      if (Overlap(leaf, b) && visit(leaf.first)) return true;
    }
    return false;
  }

 private:
  struct Node {
    double lo[3];
    double hi[3];
    int first = 0;  // internal: index of the left child (right = first + 1); item: the item
    int count = 0;  // leaf: number of items (items_[first, first + count)); internal: 0
  };
  struct Box {
    double lo[3];
    double hi[3];
  };
  // The same test as Aabb::Overlaps (faces touching count), without branches.
  static bool Overlap(const Node& n, const Box& b) {
    return static_cast<bool>((n.lo[0] <= b.hi[0]) & (b.lo[0] <= n.hi[0]) & (n.lo[1] <= b.hi[1]) &
                             (b.lo[1] <= n.hi[1]) & (n.lo[2] <= b.hi[2]) & (b.lo[2] <= n.hi[2]));
  }
  void BuildInto(std::vector<int>& order, const std::vector<Aabb>& boxes, int begin, int end, int index);

  std::vector<Node> nodes_;
  std::vector<Node> items_;  // item boxes in leaf order; `first` holds the item index
};

struct WorldData {
  WorldOptions options;
  CellCollisionGeometry cell;
  std::shared_ptr<const CellKinematics> kinematics;
  geometry::RigidTransform X_CellCage;

  std::vector<BodyData> bodies;
  std::vector<int> moving_bodies;  // indices into bodies
  std::vector<int> fixed_bodies;   // indices into bodies
  std::vector<Prim> fixed_prims;   // parallel to fixed_bodies, in the cell
  // Parallel to fixed_bodies: the body's index in model::Cage::supports, or -1 (not a support).
  std::vector<int> fixed_support;
  int num_supports = 0;
  // Pairs (i, j), i < j, of moving bodies that are checked against each other.
  std::vector<std::pair<int, int>> moving_pairs;
  // Slots (indices into moving_bodies) grouped per robot: its gantry boxes, and the rest.
  std::vector<std::vector<int>> moving_groups;

  std::vector<BarData> bars;
  std::vector<BarSeg> segs;
  std::vector<Prim> seg_prims;  // parallel to segs, at the bars' places in the cell
  std::unordered_map<std::int64_t, int> bar_index;
  // Over the fixed bodies (items 0 .. fixed_prims.size() - 1) then the bar capsules, each AABB
  // padded by kBvhPadM.
  Bvh bvh;

  // True when bodies a and b (both moving) are checked against each other.
  bool MovingPairChecked(int a, int b) const;
  bool IsCrossingPair(int bar_a, int bar_b) const;
};

// Makes *p the capsule p0-p1 (radius inflated, radius_nominal without margin), in place: the
// query context re-poses its moving bodies so at every state. The box fields of *p are left as
// they are (never read for a capsule).
inline void SetCapsulePrim(Prim* p, const Eigen::Vector3d& p0, const Eigen::Vector3d& p1, double radius,
                           double radius_nominal) {
  p->is_box = false;
  p->p0 = p0;
  p->p1 = p1;
  p->radius = radius;
  p->radius_nominal = radius_nominal;
  p->aabb.lo = p0.cwiseMin(p1).array() - radius;
  p->aabb.hi = p0.cwiseMax(p1).array() + radius;
  p->sphere_center = 0.5 * (p0 + p1);
  p->sphere_radius = 0.5 * (p1 - p0).norm() + std::max(radius, radius_nominal);
}
// Makes *p the box with axes R (in the cell) centred at `center`, in place; the capsule fields of
// *p are left as they are (never read for a box).
inline void SetBoxPrim(Prim* p, const Eigen::Matrix3d& R, const Eigen::Vector3d& center, const Eigen::Vector3d& half,
                       const Eigen::Vector3d& half_nominal) {
  p->is_box = true;
  p->R = R;
  p->center = center;
  p->half = half;
  p->half_nominal = half_nominal;
  const Eigen::Vector3d e = R.cwiseAbs() * half;
  p->aabb.lo = center - e;
  p->aabb.hi = center + e;
  p->sphere_center = center;
  p->sphere_radius = half.cwiseMax(half_nominal).norm();
}
Prim MakeCapsulePrim(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1, double radius,
                     double radius_nominal);
Prim MakeBoxPrim(const Eigen::Matrix3d& R, const Eigen::Vector3d& center, const Eigen::Vector3d& half,
                 const Eigen::Vector3d& half_nominal);

}  // namespace rebarcell::collision::internal
