#pragma once
// Workspace sampling of gantry positions (seed paper §6.2): the arm's shoulder is put at an
// offset (r, φ, Δz) from the wrist centre the TCP target needs, r = reach·Beta(α, β),
// φ ~ triangular(φ0 − π, φ0 + π, φ0) (uniform without a preferred direction), Δz ~ U(0, 1):
// x = r cos φ √(1 − Δz²), y = r sin φ √(1 − Δz²), z = r Δz, so the base stays above the target.

#include <optional>

#include "core/geometry/random_generator.h"
#include "core/geometry/rigid_transform.h"
#include "core/kinematics/cell_model.h"

namespace rebarcell::planning {

// The wrist centre robot `robot` needs for its TCP at X_CellTcp (tool0 origin moved back by
// c4 along tool0 z).
Eigen::Vector3d WristCenterFor(const kinematics::CellModel& cell, model::RobotIndex robot,
                               const geometry::RigidTransform& X_CellTcp);

// One gantry sample for robot `robot` to reach X_CellTcp; empty when the sample falls outside
// the gantry travel (the caller counts it as a sample). The shoulder height is drawn only from
// what the gantry z travel allows (the seed's distribution conditioned on it). `phi0` is the
// preferred direction (cell frame, about z) from the wrist centre to the shoulder. Draws two
// numbers from `rng` (direction, height) plus those of the Beta draw (radius), whether or not
// the sample is inside the travel. Not thread-safe for `rng`.
std::optional<Eigen::Vector3d> SampleGantry(const kinematics::CellModel& cell,
                                            model::RobotIndex robot,
                                            const geometry::RigidTransform& X_CellTcp,
                                            std::optional<double> phi0, double beta_alpha,
                                            double beta_beta, geometry::RandomGenerator& rng);

}  // namespace rebarcell::planning
