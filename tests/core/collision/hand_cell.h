#pragma once
// Small hand-built cells and cages for the collision tests: frames that only translate (three
// joints per frame: x, y, z), so every expected answer can be worked out by hand.

#include <algorithm>
#include <memory>
#include <string>
#include <vector>

#include "core/collision/collision_geometry.h"
#include "core/collision/collision_world.h"
#include "core/model/cage.h"

namespace rebarcell::collision::testing {

// Frame f sits at (q[3f], q[3f+1], q[3f+2]) with the cell's axes.
class TranslatingKinematics final : public CellKinematics {
 public:
  explicit TranslatingKinematics(int num_frames) : num_frames_(num_frames) {}
  int num_joints() const override { return 3 * num_frames_; }
  void ComputeFramePoses(const JointVector& q, std::vector<geometry::RigidTransform>* X) const override {
    X->resize(num_frames_);
    for (int f = 0; f < num_frames_; ++f) (*X)[f] = geometry::RigidTransform(Eigen::Vector3d(q.segment<3>(3 * f)));
  }
  // Exact: every point of a frame moves by that frame's displacement; a payload at a TCP frame
  // moves with it.
  double PointTravelBound(const JointVector& a, const JointVector& b,
                          const std::vector<double>&) const override {
    double m = 0.0;
    for (int f = 0; f < num_frames_; ++f) m = std::max(m, (b.segment<3>(3 * f) - a.segment<3>(3 * f)).norm());
    return m;
  }
  double MaxRevoluteChange(const JointVector&, const JointVector&) const override { return 0.0; }

 private:
  int num_frames_;
};

inline model::Rebar StraightBar(int id, const std::string& mark, double diameter_m, const Eigen::Vector3d& a,
                                const Eigen::Vector3d& b) {
  model::Rebar bar;
  bar.id = model::RebarId(id);
  bar.mark = mark;
  bar.diameter_m = diameter_m;
  bar.centerline_Rebar.vertices = {a, b};
  bar.centerline_Rebar.bend_radius_m = {0.0, 0.0};
  return bar;
}

// A U-bar in the plane y = y0: legs down from z_top to z_bottom at x0 and x1, bends of radius r.
inline model::Rebar UBar(int id, const std::string& mark, double diameter_m, double x0, double x1, double y0,
                         double z_top, double z_bottom, double bend_radius_m) {
  model::Rebar bar;
  bar.id = model::RebarId(id);
  bar.mark = mark;
  bar.shape = model::ShapeKind::kU;
  bar.diameter_m = diameter_m;
  bar.centerline_Rebar.vertices = {{x0, y0, z_top}, {x0, y0, z_bottom}, {x1, y0, z_bottom}, {x1, y0, z_top}};
  bar.centerline_Rebar.bend_radius_m = {0.0, bend_radius_m, bend_radius_m, 0.0};
  return bar;
}

inline CapsuleShape Capsule(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1, double r) {
  return CapsuleShape{p0, p1, r};
}

inline BoxShape Box(const Eigen::Vector3d& center, const Eigen::Vector3d& size) {
  return BoxShape{geometry::RigidTransform(center), size};
}

// Exact margins: no inflation, so hand-computed distances are the judged distances.
inline WorldOptions ExactOptions() {
  WorldOptions o;
  o.bar_margin_m = 0.0;
  o.robot_margin_m = 0.0;
  o.structure_margin_m = 0.0;
  return o;
}

}  // namespace rebarcell::collision::testing
