#include "core/collision/cell_geometry.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>

#include "core/collision/narrowphase.h"
#include "core/collision/world_data.h"
#include "core/geometry/random_generator.h"

namespace rebarcell::collision {
namespace {

using kinematics::Frame;
using kinematics::kNumFrames;
using kinematics::kNumRobots;

bool NameHas(const std::string& name, const char* word) { return name.find(word) != std::string::npos; }

BodyKind ToolBodyKind(const kinematics::ToolDescription& tool, const std::string& name) {
  if (tool.kind == kinematics::ToolKind::kGripper) {
    return (NameHas(name, "finger") || NameHas(name, "jaw")) ? BodyKind::kGripperJaw : BodyKind::kGripperBody;
  }
  return NameHas(name, "nose") ? BodyKind::kToolNose : BodyKind::kToolBody;
}

// Farthest point of a body from its frame's origin, with `margin` added.
double Extent(const kinematics::Capsule& c, double margin) {
  return std::max(c.p0.norm(), c.p1.norm()) + c.radius_m + margin;
}
double Extent(const kinematics::Box& b, double margin) {
  return b.X_FrameBox.translation().norm() + (b.size_m / 2.0 + Eigen::Vector3d::Constant(margin)).norm();
}

// Per robot: R[j] for arm joints j = 0..5 (without payload) and the chain distance from joint j
// to the TCP.
struct RobotReach {
  std::array<double, 6> R{};
  std::array<double, 6> to_tcp{};
};

class CellModelKinematics final : public CellKinematics {
 public:
  CellModelKinematics(const kinematics::CellModel& cell, const WorldOptions& options) : cell_(cell) {
    const double m = options.robot_margin_m;
    for (int r = 0; r < kNumRobots; ++r) {
      const kinematics::RobotDescription& rd = cell_.robot(r);
      std::array<double, kNumFrames> ext{};
      auto add_capsules = [&](const std::vector<kinematics::Capsule>& cs) {
        for (const auto& c : cs) ext[static_cast<int>(c.frame)] = std::max(ext[static_cast<int>(c.frame)], Extent(c, m));
      };
      auto add_boxes = [&](const std::vector<kinematics::Box>& bs) {
        for (const auto& b : bs) ext[static_cast<int>(b.frame)] = std::max(ext[static_cast<int>(b.frame)], Extent(b, m));
      };
      add_capsules(rd.arm.capsules);
      add_boxes(rd.arm.boxes);
      add_capsules(rd.tool.capsules);
      add_boxes(rd.tool.boxes);
      // Offsets between consecutive frames outboard of link_1: link_k -> link_k+1, link_6 ->
      // tool0, tool0 -> tcp.
      std::array<double, kNumFrames> offset_to_next{};
      for (int k = 1; k < 6; ++k) {
        offset_to_next[static_cast<int>(Frame::kLink1) + k - 1] = rd.arm.joints[k].X_ParentJoint.translation().norm();
      }
      offset_to_next[static_cast<int>(Frame::kLink6)] = rd.arm.X_Link6Tool0.translation().norm();
      offset_to_next[static_cast<int>(Frame::kTool0)] = rd.tool.X_Tool0Tcp.translation().norm();
      RobotReach& reach = reach_[r];
      for (int j = 0; j < 6; ++j) {
        const int first = static_cast<int>(Frame::kLink1) + j;
        double chain = 0.0;
        double R = 0.0;
        for (int f = first; f <= static_cast<int>(Frame::kTcp); ++f) {
          R = std::max(R, chain + ext[f]);
          if (f == static_cast<int>(Frame::kTcp)) reach.to_tcp[j] = chain;
          chain += offset_to_next[f];
        }
        reach.R[j] = R;
      }
    }
  }

  int num_joints() const override { return kinematics::kCellDof; }

  void ComputeFramePoses(const JointVector& q, std::vector<geometry::RigidTransform>* X) const override {
    X->resize(kNumRobots * kNumFrames);
    for (int r = 0; r < kNumRobots; ++r) {
      const kinematics::RobotQ q_r = q.segment<kinematics::kDofPerRobot>(r * kinematics::kDofPerRobot);
      cell_.ComputeRobotFrames(r, q_r, X->data() + r * kNumFrames);
    }
  }

  // Recomputes only the robots whose nine joints differ (bitwise) from q_prev: a robot's frames
  // depend on its own joints alone, so the others' poses in *X are already those of q.
  void UpdateFramePoses(const JointVector& q, const JointVector& q_prev,
                        std::vector<geometry::RigidTransform>* X) const override {
    if (static_cast<int>(X->size()) != kNumRobots * kNumFrames || q_prev.size() != q.size()) {
      ComputeFramePoses(q, X);
      return;
    }
    for (int r = 0; r < kNumRobots; ++r) {
      const int o = r * kinematics::kDofPerRobot;
      if (std::memcmp(q.data() + o, q_prev.data() + o, sizeof(double) * kinematics::kDofPerRobot) == 0) continue;
      const kinematics::RobotQ q_r = q.segment<kinematics::kDofPerRobot>(o);
      cell_.ComputeRobotFrames(r, q_r, X->data() + r * kNumFrames);
    }
  }

  double PointTravelBound(const JointVector& a, const JointVector& b,
                          const std::vector<double>& payload) const override {
    double worst = 0.0;
    for (int r = 0; r < kNumRobots; ++r) {
      const int o = r * kinematics::kDofPerRobot;
      const double rho = r < static_cast<int>(payload.size()) ? payload[r] : 0.0;
      double bound = (b.segment<3>(o) - a.segment<3>(o)).norm();
      for (int j = 0; j < 6; ++j) {
        const double R = std::max(reach_[r].R[j], reach_[r].to_tcp[j] + rho);
        bound += R * std::abs(b[o + 3 + j] - a[o + 3 + j]);
      }
      worst = std::max(worst, bound);
    }
    return worst;
  }

  double MaxRevoluteChange(const JointVector& a, const JointVector& b) const override {
    double m = 0.0;
    for (int r = 0; r < kNumRobots; ++r) {
      for (int j = 0; j < 6; ++j) {
        const int i = r * kinematics::kDofPerRobot + 3 + j;
        m = std::max(m, std::abs(b[i] - a[i]));
      }
    }
    return m;
  }

 private:
  kinematics::CellModel cell_;
  std::array<RobotReach, kNumRobots> reach_;
};

}  // namespace

namespace {

// Signed distance of two posed robot bodies with `margin` added to each; +inf for box pairs
// (never detected as "always").
double InflatedDistance(const BodySpec& a, const geometry::RigidTransform& Xa, const BodySpec& b,
                        const geometry::RigidTransform& Xb, double margin) {
  const auto* ca = std::get_if<CapsuleShape>(&a.shape);
  const auto* cb = std::get_if<CapsuleShape>(&b.shape);
  if (ca && cb) {
    return ClosestSegmentSegment(Xa * ca->p0, Xa * ca->p1, Xb * cb->p0, Xb * cb->p1).distance_m - ca->radius_m -
           cb->radius_m - 2 * margin;
  }
  if (ca || cb) {
    const CapsuleShape& c = ca ? *ca : *cb;
    const geometry::RigidTransform& Xc = ca ? Xa : Xb;
    const BoxShape& box = ca ? std::get<BoxShape>(b.shape) : std::get<BoxShape>(a.shape);
    const geometry::RigidTransform X_BoxCell = ((ca ? Xb : Xa) * box.X_FrameBox).inverse();
    const Eigen::Vector3d half = box.size_m / 2 + Eigen::Vector3d::Constant(margin);
    return ClosestSegmentBox(X_BoxCell * (Xc * c.p0), X_BoxCell * (Xc * c.p1), half).distance_m - c.radius_m - margin;
  }
  return std::numeric_limits<double>::infinity();
}

void FindAlwaysCollidingPairs(const kinematics::CellModel& cell, const WorldOptions& options,
                              CellCollisionGeometry* g) {
  const CollisionWorld probe(*g, nullptr, model::Cage{}, geometry::RigidTransform(), options);
  const internal::WorldData& w = probe.data();
  for (int r = 0; r < kNumRobots; ++r) {
    std::vector<std::pair<int, int>> pairs;
    for (const auto& [i, j] : w.moving_pairs) {
      if (w.bodies[i].robot == r && w.bodies[j].robot == r) pairs.emplace_back(i, j);
    }
    std::vector<bool> ever_free(pairs.size(), false);
    geometry::RandomGenerator rng(0x5eed0000u + static_cast<unsigned>(r));
    kinematics::RobotQ q = cell.robot(r).home;
    for (int n = 0; n < 2000; ++n) {
      for (int j = 0; j < 6; ++j) {
        const kinematics::JointLimits& l = cell.robot(r).arm.joints[j].limits;
        q[3 + j] = rng.Uniform(l.lower, l.upper);
      }
      const kinematics::RobotFrames f = cell.ComputeRobotFrames(r, q);
      for (std::size_t k = 0; k < pairs.size(); ++k) {
        if (ever_free[k]) continue;
        const BodySpec& a = g->bodies[pairs[k].first];
        const BodySpec& b = g->bodies[pairs[k].second];
        const int fa = a.frame - r * kNumFrames;
        const int fb = b.frame - r * kNumFrames;
        if (InflatedDistance(a, f.X_Cell[fa], b, f.X_Cell[fb], options.robot_margin_m) >= kTouchDistanceM) {
          ever_free[k] = true;
        }
      }
    }
    for (std::size_t k = 0; k < pairs.size(); ++k) {
      if (!ever_free[k]) g->skipped_body_pairs.push_back(pairs[k]);
    }
  }
}

}  // namespace

CellCollisionGeometry CellCollisionGeometryFrom(const kinematics::CellModel& cell, const WorldOptions& options) {
  CellCollisionGeometry g;
  const kinematics::CellDescription& d = cell.description();
  for (int r = 0; r < kNumRobots; ++r) {
    for (int f = 0; f < kNumFrames; ++f) g.frames.push_back({kinematics::ToString(static_cast<Frame>(f)), r});
    g.tcp_frame.push_back(CellFrameIndex(r, Frame::kTcp));
    const kinematics::RobotDescription& rd = d.robots[r];
    auto capsule = [&](const kinematics::Capsule& c, BodyKind kind) {
      g.bodies.push_back({c.name, kind, r, CellFrameIndex(r, c.frame), CapsuleShape{c.p0, c.p1, c.radius_m}});
    };
    auto box = [&](const kinematics::Box& b, BodyKind kind) {
      g.bodies.push_back({b.name, kind, r, CellFrameIndex(r, b.frame), BoxShape{b.X_FrameBox, b.size_m}});
    };
    for (const auto& b : rd.arm.boxes) box(b, b.frame == Frame::kBase ? BodyKind::kRobotBase : BodyKind::kRobotLink);
    for (const auto& c : rd.arm.capsules) capsule(c, c.frame == Frame::kBase ? BodyKind::kRobotBase : BodyKind::kRobotLink);
    for (const auto& c : rd.tool.capsules) capsule(c, ToolBodyKind(rd.tool, c.name));
    for (const auto& b : rd.tool.boxes) box(b, ToolBodyKind(rd.tool, b.name));
    for (const auto& b : rd.gantry.boxes) {
      box(b, b.frame == Frame::kBridge ? BodyKind::kGantryBridge : BodyKind::kGantryRam);
    }
    for (const auto& [a, b] : d.self_collision_skip) g.skipped_frame_pairs.emplace_back(CellFrameIndex(r, a), CellFrameIndex(r, b));
  }
  const kinematics::TableDescription& t = d.table;
  g.bodies.push_back({"table", BodyKind::kTable, -1, kCellFrame,
                      BoxShape{geometry::RigidTransform(Eigen::Vector3d(t.top_center_m - Eigen::Vector3d(0, 0, t.size_m.z() / 2))),
                               t.size_m}});
  for (const auto& s : d.fixture.supports) {
    g.bodies.push_back({"fixture " + s.name, BodyKind::kFixture, -1, kCellFrame,
                        BoxShape{d.fixture.X_CellFixture * s.X_FrameBox, s.size_m}});
  }
  for (const auto& s : d.static_boxes) {
    g.bodies.push_back({s.name, BodyKind::kStructure, -1, kCellFrame, BoxShape{s.X_FrameBox, s.size_m}});
  }
  FindAlwaysCollidingPairs(cell, options, &g);
  return g;
}

std::shared_ptr<const CellKinematics> MakeCellKinematics(const kinematics::CellModel& cell, const WorldOptions& options) {
  return std::make_shared<CellModelKinematics>(cell, options);
}

CollisionWorld BuildCollisionWorld(const kinematics::CellModel& cell, const model::Cage& cage, const WorldOptions& options,
                                   const std::optional<geometry::RigidTransform>& X_CellCage) {
  geometry::RigidTransform X;
  if (X_CellCage) {
    X = *X_CellCage;
  } else if (cage.X_CellCage) {
    X = *cage.X_CellCage;
  } else {
    X = kinematics::DefaultCagePlacement(cell, cage);
  }
  return CollisionWorld(CellCollisionGeometryFrom(cell, options), MakeCellKinematics(cell, options), cage, X, options);
}

}  // namespace rebarcell::collision
