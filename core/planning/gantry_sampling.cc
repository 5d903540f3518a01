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
  const Eigen::Vector3d wc = WristCenterFor(cell, robot, X_CellTcp);
  // The base origin is c1 from the shoulder along the base z axis (and a1 across it; a1 = 0 for
  // the IRB 1200): with the arm hanging, base z points down, so the base is above the shoulder.
  const geometry::RigidTransform X_CellBase0 = cell.X_CellBase(robot, Eigen::Vector3d::Zero());
  const Eigen::Vector3d z_base = X_CellBase0.rotation().col(2);
  const auto& limits = cell.joint_limits();
  // The height of the shoulder above the wrist centre, dz * r, is uniform on the hemisphere; only
  // the part of it that puts the gantry within its z travel is drawn from (the same distribution,
  // conditioned on the travel; a tie or grip low in the cell otherwise wastes most samples).
  // Gantry z is affine in the shoulder height, so the condition is an interval of dz.
  auto gantry_z_at = [&](double dz) {
    return cell.GantryForBaseOrigin(robot, wc + Eigen::Vector3d(0, 0, r * dz) - opw.c1 * z_base).z();
  };
  const auto& lz = limits[kinematics::CellJointIndex(robot, 2)];
  double dz_lo = 0.0, dz_hi = 1.0;
  const double z0 = gantry_z_at(0.0), z1 = gantry_z_at(1.0);
  if (std::abs(z1 - z0) > 1e-9) {
    const double a = (lz.lower - z0) / (z1 - z0), b = (lz.upper - z0) / (z1 - z0);
    dz_lo = std::max(dz_lo, std::min(a, b));
    dz_hi = std::min(dz_hi, std::max(a, b));
  }
  const double u = rng.Uniform01();
  if (dz_lo > dz_hi) return std::nullopt;
  const double dz = dz_lo + (dz_hi - dz_lo) * u;
  const double h = std::sqrt(std::max(0.0, 1.0 - dz * dz));
  const Eigen::Vector3d shoulder = wc + Eigen::Vector3d(r * std::cos(phi) * h,
                                                        r * std::sin(phi) * h, r * dz);
  const Eigen::Vector3d p_base = shoulder - opw.c1 * z_base;
  const Eigen::Vector3d g = cell.GantryForBaseOrigin(robot, p_base);
  for (int i = 0; i < 3; ++i) {
    const auto& l = limits[kinematics::CellJointIndex(robot, i)];
    if (g[i] < l.lower || g[i] > l.upper) return std::nullopt;
  }
  return g;
}

}  // namespace rebarcell::planning
