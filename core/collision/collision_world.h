#pragma once
// The collision world of one (cell, cage): every body of the cell, every bar of the cage as a
// chain of capsules, built once and never changed. Queries (collision_queries.h) take the world
// and a per-thread QueryContext (query_context.h).

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/collision/collision_geometry.h"
#include "core/geometry/polyline.h"
#include "core/geometry/rigid_transform.h"
#include "core/model/cage.h"

namespace rebarcell::collision {

// Margins and tolerances of a world. Every margin inflates the body (capsule radius, box half
// extents), so two bodies collide when their inflated shapes are closer than 1 nm
// (kTouchDistanceM); touching is a collision. See docs/decisions.md (collision) for the defaults.
struct WorldOptions {
  // Added to every bar's radius d/2 against robots, tools, gantries and structure, and against
  // bars that are not its crossing partners.
  double bar_margin_m = 0.002;
  // Added to robot links, bases, tools and gantry boxes.
  double robot_margin_m = 0.005;
  // Added to the table, the fixture and other fixed structure (not to cage supports).
  double structure_margin_m = 0.0;
  // Two bars of the cage at a crossing may overlap by this much (nominal radii, no margin); a
  // held bar may also rest on a cage support or in the fixture with this much overlap.
  double contact_tolerance_m = model::kDefaultContactToleranceM;
  // Bars whose nominal surfaces are at most this far apart at their places in the cage are
  // crossing partners (same default as model::CrossingOptions::gap_tolerance_m).
  double crossing_gap_m = 0.006;
  // Chord error when a centreline is sampled into capsules; capsules on a bend arc get this
  // added to their radius, so the chain encloses the bent bar.
  double chord_error_m = geometry::kDefaultChordErrorM;
  // Straight stretches of a bar longer than this become several capsules on the same axis (the
  // same shape, tighter broadphase boxes). Off by default: measured on rc6, 0.3 m pieces made
  // state checks 1.5x and bar distances 1.4x slower (more probes and leaves; bench/collision.md).
  double max_capsule_length_m = 100.0;
};

// A joint vector argument: accepts Eigen::VectorXd, kinematics::CellQ or a segment, no copy.
using JointVector = Eigen::Ref<const Eigen::VectorXd>;

// Two inflated shapes closer than this collide (so exact touching is a collision).
inline constexpr double kTouchDistanceM = 1e-9;

// Maps a cell state (joint vector) to the poses of the frames of a CellCollisionGeometry and
// bounds how far body points travel between two states. Implementations are immutable and
// thread-safe (all methods const, no mutable state). The cell adapter (cell_geometry.h) wraps
// kinematics::CellModel; tests use small hand-written ones.
class CellKinematics {
 public:
  virtual ~CellKinematics() = default;
  // Length of the joint vector (27 for the default cell).
  virtual int num_joints() const = 0;
  // X_CellFrame for every frame of the geometry, in its order. `q` has num_joints() entries.
  virtual void ComputeFramePoses(const JointVector& q,
                                 std::vector<geometry::RigidTransform>* X_CellFrame) const = 0;
  // The same poses as ComputeFramePoses(q, X_CellFrame), bit for bit, given that *X_CellFrame
  // holds the poses of q_prev (ComputeFramePoses or UpdateFramePoses of q_prev): an
  // implementation may recompute only the frames of joints that differ from q_prev. The
  // default recomputes every frame. Queries use it for consecutive states of one context.
  virtual void UpdateFramePoses(const JointVector& q, const JointVector& q_prev,
                                std::vector<geometry::RigidTransform>* X_CellFrame) const {
    (void)q_prev;
    ComputeFramePoses(q, X_CellFrame);
  }
  // An upper bound (m) on how far any point of any body moves while q goes linearly from q_a to
  // q_b, including a payload held at robot r's TCP whose points lie within
  // payload_radius_m[r] of that TCP (0 when robot r carries nothing; may be empty).
  virtual double PointTravelBound(const JointVector& q_a, const JointVector& q_b,
                                  const std::vector<double>& payload_radius_m) const = 0;
  // Largest change (rad) of any revolute joint between q_a and q_b.
  virtual double MaxRevoluteChange(const JointVector& q_a, const JointVector& q_b) const = 0;
};

// Which bars of the cage are in the scene: one bit per bar, indexed by the world's bar index
// (CollisionWorld::bar_index). Value type; thread-compatible. Cheap to copy (a few words).
class BarMask {
 public:
  BarMask() = default;
  BarMask(int num_bars, bool present);
  int size() const { return size_; }
  bool test(int bar) const { return (words_[bar >> 6] >> (bar & 63)) & 1u; }
  void set(int bar, bool present);
  int count() const;
  friend bool operator==(const BarMask&, const BarMask&) = default;

 private:
  int size_ = 0;
  std::vector<std::uint64_t> words_;
};

namespace internal {
struct WorldData;
}

// The immutable collision world of one cell and one cage placed in the cell by X_CellCage.
// Built once; thread-safe: every method is const and the world is never changed, so one world
// may be shared by any number of threads (each with its own QueryContext). Copies share the
// same data.
class CollisionWorld {
 public:
  // Builds the world. `kinematics` maps states to frame poses (may be null: then only the
  // pose-level queries work). Throws std::invalid_argument naming the bar, body or frame when
  // the input is bad (a bar with no length or diameter <= 0, duplicate bar ids, a body on an
  // unknown frame, negative sizes or margins).
  CollisionWorld(CellCollisionGeometry cell, std::shared_ptr<const CellKinematics> kinematics,
                 const model::Cage& cage, const geometry::RigidTransform& X_CellCage,
                 const WorldOptions& options = {});

  const WorldOptions& options() const;
  const CellCollisionGeometry& cell() const;
  // Null when the world was built without kinematics.
  const CellKinematics* kinematics() const;
  const geometry::RigidTransform& X_CellCage() const;

  int num_frames() const;
  int num_bodies() const;
  // Full name of cell body i for reports ("robot 2 link_3", "table", "support chair 3").
  const std::string& body_name(int body) const;
  BodyKind body_kind(int body) const;
  int body_robot(int body) const;

  // Cage supports (model::Cage::supports, in that order) are cell bodies of kind kSupport.
  int num_supports() const;
  // Cell body index of support `support` (index into model::Cage::supports), or -1.
  int support_body(int support) const;

  int num_bars() const;
  int num_bar_capsules() const;
  // Index of the bar with id `id`, or -1.
  int bar_index(model::RebarId id) const;
  model::RebarId bar_id(int bar) const;
  // The bar's label (mark or "#id") as used in reports: "bar A-17".
  const std::string& bar_label(int bar) const;
  // Pose of the bar's Rebar frame at its place in the cage, in the cell.
  const geometry::RigidTransform& X_CellRebar(int bar) const;
  // Bar indices, sorted, whose nominal surfaces are within options().crossing_gap_m of bar
  // `bar` at their places in the cage.
  const std::vector<int>& crossing_partners(int bar) const;

  // All bars present / none present.
  BarMask AllBars() const { return BarMask(num_bars(), true); }
  BarMask NoBars() const { return BarMask(num_bars(), false); }

  const internal::WorldData& data() const { return *data_; }

 private:
  std::shared_ptr<const internal::WorldData> data_;
};

}  // namespace rebarcell::collision
