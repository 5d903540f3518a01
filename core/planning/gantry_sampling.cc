#include "core/planning/gantry_sampling.h"

#include <cmath>

namespace rebarcell::planning {

Eigen::Vector3d WristCenterFor(const kinematics::CellModel& cell, model::RobotIndex robot,
                               const geometry::RigidTransform& X_CellTcp) {
  const geometry::RigidTransform X_CellTool0 =
      X_CellTcp * cell.robot(robot).tool.X_Tool0Tcp.inverse();
  const double c4 = cell.opw_arm(robot).params.c4;
  return X_CellTool0.translation() - c4 * X_CellTool0.rotation().col(2);
}

std::optional<Eigen::Vector3d> SampleGantry(const kinematics::CellModel& cell,
                                            model::RobotIndex robot,
                                            const geometry::RigidTransform& X_CellTcp,
                                            std::optional<double> phi0, double beta_alpha,
                                            double beta_beta, geometry::RandomGenerator& rng) {
  const kinematics::OpwParameters& opw = cell.opw_arm(robot).params;
  const double reach = opw.reach_m();
  const double r = reach * rng.Beta(beta_alpha, beta_beta);
  const double phi = phi0 ? rng.Triangular(*phi0 - M_PI, *phi0 + M_PI, *phi0)
                          : rng.Uniform(-M_PI, M_PI);
  const double dz = rng.Uniform01();
  const double h = std::sqrt(std::max(0.0, 1.0 - dz * dz));
  const Eigen::Vector3d wc = WristCenterFor(cell, robot, X_CellTcp);
  const Eigen::Vector3d shoulder = wc + Eigen::Vector3d(r * std::cos(phi) * h,
                                                        r * std::sin(phi) * h, r * dz);
  // The base origin is c1 from the shoulder along the base z axis (and a1 across it; a1 = 0 for
  // the IRB 1200): with the arm hanging, base z points down, so the base is above the shoulder.
  const geometry::RigidTransform X_CellBase0 = cell.X_CellBase(robot, Eigen::Vector3d::Zero());
  const Eigen::Vector3d z_base = X_CellBase0.rotation().col(2);
  const Eigen::Vector3d p_base = shoulder - opw.c1 * z_base;
  const Eigen::Vector3d g = cell.GantryForBaseOrigin(robot, p_base);
  const auto& limits = cell.joint_limits();
  for (int i = 0; i < 3; ++i) {
    const auto& l = limits[kinematics::CellJointIndex(robot, i)];
    if (g[i] < l.lower || g[i] > l.upper) return std::nullopt;
  }
  return g;
}

}  // namespace rebarcell::planning
