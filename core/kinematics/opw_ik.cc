#include "core/kinematics/opw_ik.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace rebarcell::kinematics {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kTwoPi = 2.0 * std::numbers::pi;

// Wraps to [-pi, pi).
double Wrap(double a) {
  double w = std::fmod(a + kPi, kTwoPi);
  if (w < 0) w += kTwoPi;
  return w - kPi;
}

// acos of x when |x| <= 1 (up to rounding: |x| <= 1 + 1e-14 is clamped); NaN otherwise.
double SafeAcos(double x) {
  if (x > 1.0) return x <= 1.0 + 1e-14 ? 0.0 : std::nan("");
  if (x < -1.0) return x >= -1.0 - 1e-14 ? kPi : std::nan("");
  return std::acos(x);
}

Eigen::Matrix3d Rz(double a) {
  const double c = std::cos(a), s = std::sin(a);
  Eigen::Matrix3d R;
  R << c, -s, 0, s, c, 0, 0, 0, 1;
  return R;
}
Eigen::Matrix3d Ry(double a) {
  const double c = std::cos(a), s = std::sin(a);
  Eigen::Matrix3d R;
  R << c, 0, s, 0, 1, 0, -s, 0, c;
  return R;
}

bool FinitePose(const geometry::RigidTransform& X) {
  return X.rotation().allFinite() && X.translation().allFinite();
}

bool Orthonormal(const Eigen::Matrix3d& R) {
  return (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() <= 1e-6 &&
         R.determinant() > 0.0;
}

}  // namespace

double OpwParameters::reach_m() const { return c2 + std::sqrt(a2 * a2 + c3 * c3); }

bool OpwArm::WithinLimits(const ArmQ& q) const {
  for (int i = 0; i < 6; ++i) {
    if (!(q[i] >= lower_rad[i] && q[i] <= upper_rad[i])) return false;
  }
  return true;
}

const char* ToString(IkStatus status) {
  switch (status) {
    case IkStatus::kSuccess: return "success";
    case IkStatus::kUnreachable: return "unreachable";
    case IkStatus::kOutsideLimits: return "outside_joint_limits";
    case IkStatus::kInvalidInput: return "invalid_input";
  }
  return "unknown";
}

Eigen::Vector3d OpwWristCenter(const OpwParameters& p, const ArmQ& q) {
  double t[6];
  for (int i = 0; i < 6; ++i) t[i] = p.signs[i] * q[i] - p.offsets_rad[i];
  const double psi3 = std::atan2(p.a2, p.c3);
  const double k = std::sqrt(p.a2 * p.a2 + p.c3 * p.c3);
  const double cx1 = p.c2 * std::sin(t[1]) + k * std::sin(t[1] + t[2] + psi3) + p.a1;
  const double cy1 = p.b;
  const double cz1 = p.c2 * std::cos(t[1]) + k * std::cos(t[1] + t[2] + psi3);
  const double c1 = std::cos(t[0]), s1 = std::sin(t[0]);
  return {cx1 * c1 - cy1 * s1, cx1 * s1 + cy1 * c1, cz1 + p.c1};
}

geometry::RigidTransform OpwForward(const OpwParameters& p, const ArmQ& q) {
  double t[6];
  for (int i = 0; i < 6; ++i) t[i] = p.signs[i] * q[i] - p.offsets_rad[i];
  const Eigen::Vector3d C = OpwWristCenter(p, q);
  const Eigen::Matrix3d R = Rz(t[0]) * Ry(t[1] + t[2]) * Rz(t[3]) * Ry(t[4]) * Rz(t[5]);
  return geometry::RigidTransform(R, C + p.c4 * R.col(2));
}

IkResult SolveOpwIk(const OpwArm& arm, const geometry::RigidTransform& X_BaseTool0,
                    const ArmQ& q_seed, const IkOptions& options) {
  IkResult result;
  SolveOpwIk(arm, X_BaseTool0, q_seed, options, result);
  return result;
}

void SolveOpwIk(const OpwArm& arm, const geometry::RigidTransform& X_BaseTool0,
                const ArmQ& q_seed, const IkOptions& options, IkResult& result) {
  result.solutions.clear();
  result.wrist_singular = false;
  result.status = IkStatus::kUnreachable;
  if (!FinitePose(X_BaseTool0) || !Orthonormal(X_BaseTool0.rotation()) || !q_seed.allFinite()) {
    result.status = IkStatus::kInvalidInput;
    return;
  }
  const OpwParameters& p = arm.params;
  const Eigen::Matrix3d& R = X_BaseTool0.rotation();
  const Eigen::Vector3d C = X_BaseTool0.translation() - p.c4 * R.col(2);

  // Seed in OPW angles (for the shoulder and wrist singularities).
  double seed_theta[6];
  for (int i = 0; i < 6; ++i) seed_theta[i] = p.signs[i] * q_seed[i] - p.offsets_rad[i];

  // Position part (paper, section 3.2).
  const double cx0 = C.x(), cy0 = C.y(), cz0 = C.z();
  const double rho2 = cx0 * cx0 + cy0 * cy0 - p.b * p.b;
  if (!(rho2 >= 0.0)) return;  // the wrist centre is inside the lateral offset cylinder
  const double nx1 = std::sqrt(rho2) - p.a1;
  const double dz = cz0 - p.c1;
  const double s1_2 = nx1 * nx1 + dz * dz;
  const double s2_2 = (nx1 + 2.0 * p.a1) * (nx1 + 2.0 * p.a1) + dz * dz;
  const double k_2 = p.a2 * p.a2 + p.c3 * p.c3;
  const double k = std::sqrt(k_2);
  const double s1 = std::sqrt(s1_2), s2 = std::sqrt(s2_2);

  double theta1_i, theta1_ii;
  if (std::sqrt(cx0 * cx0 + cy0 * cy0) < 1e-12) {
    // Shoulder singularity: the wrist centre is on the J1 axis; any J1 works, keep the seed's.
    theta1_i = seed_theta[0];
    theta1_ii = seed_theta[0] - kPi;
  } else {
    const double base = std::atan2(cy0, cx0);
    const double lateral = std::atan2(p.b, nx1 + p.a1);
    theta1_i = base - lateral;
    theta1_ii = base + lateral - kPi;
  }

  const double tmp1 = s1 > 0 ? SafeAcos((s1_2 + p.c2 * p.c2 - k_2) / (2.0 * s1 * p.c2))
                             : std::nan("");
  const double tmp2 = std::atan2(nx1, dz);
  const double tmp3 = s2 > 0 ? SafeAcos((s2_2 + p.c2 * p.c2 - k_2) / (2.0 * s2 * p.c2))
                             : std::nan("");
  const double tmp4 = std::atan2(nx1 + 2.0 * p.a1, dz);
  const double tmp5 = SafeAcos((s1_2 - p.c2 * p.c2 - k_2) / (2.0 * p.c2 * k));
  const double tmp6 = std::atan2(p.a2, p.c3);
  const double tmp7 = SafeAcos((s2_2 - p.c2 * p.c2 - k_2) / (2.0 * p.c2 * k));

  struct ArmBranch {
    double t1, t2, t3;
    bool valid;
  };
  const bool ok_i = !std::isnan(tmp1) && !std::isnan(tmp5);
  const bool ok_ii = !std::isnan(tmp3) && !std::isnan(tmp7);
  const ArmBranch branches[4] = {
      {theta1_i, -tmp1 + tmp2, tmp5 - tmp6, ok_i},
      {theta1_i, tmp1 + tmp2, -tmp5 - tmp6, ok_i},
      {theta1_ii, -tmp3 - tmp4, tmp7 - tmp6, ok_ii},
      {theta1_ii, tmp3 - tmp4, -tmp7 - tmp6, ok_ii},
  };
  if (!ok_i && !ok_ii) return;  // kUnreachable

  bool any_branch = false;
  for (const ArmBranch& br : branches) {
    if (!br.valid) continue;
    any_branch = true;
    // Wrist: M = R_03^T R = Rz(t4) Ry(t5) Rz(t6) (ZYZ Euler angles).
    const Eigen::Matrix3d R03 = Rz(br.t1) * Ry(br.t2 + br.t3);
    const Eigen::Matrix3d M = R03.transpose() * R;
    const double s5 = std::hypot(M(0, 2), M(1, 2));
    const double t5 = std::atan2(s5, M(2, 2));
    double t4_a;
    bool singular = false;
    if (s5 < options.wrist_singularity_tolerance) {
      singular = true;
      t4_a = seed_theta[3];
    } else {
      t4_a = std::atan2(M(1, 2), M(0, 2));
    }
    result.wrist_singular = result.wrist_singular || singular;
    // Two wrist flips: (t4, t5) and (t4 + pi, -t5). t6 follows exactly from the rotation that
    // remains, so that every solution reproduces R to rounding even near the singularity.
    const double wrist[2][2] = {{t4_a, t5}, {t4_a + kPi, -t5}};
    for (const auto& w : wrist) {
      const Eigen::Matrix3d N = Ry(w[1]).transpose() * Rz(w[0]).transpose() * M;
      const double t6 = std::atan2(N(1, 0), N(0, 0));
      const double theta[6] = {br.t1, br.t2, br.t3, w[0], w[1], t6};
      // To joint values, each wrapped to [-pi, pi), then every +-2 pi variant within limits.
      double cand[6][3];
      int ncand[6];
      bool feasible = true;
      for (int j = 0; j < 6; ++j) {
        const double qj = Wrap((theta[j] + p.offsets_rad[j]) * p.signs[j]);
        ncand[j] = 0;
        const double options_j[3] = {qj, qj - kTwoPi, qj + kTwoPi};
        const int nopt = options.include_2pi_variants ? 3 : 1;
        for (int m = 0; m < nopt; ++m) {
          const double v = options_j[m];
          if (v >= arm.lower_rad[j] && v <= arm.upper_rad[j]) cand[j][ncand[j]++] = v;
        }
        if (ncand[j] == 0) {
          feasible = false;
          break;
        }
      }
      if (!feasible) continue;
      int idx[6] = {0, 0, 0, 0, 0, 0};
      for (;;) {
        ArmQ q;
        for (int j = 0; j < 6; ++j) q[j] = cand[j][idx[j]];
        bool duplicate = false;
        for (const ArmQ& other : result.solutions) {
          if ((other - q).cwiseAbs().maxCoeff() <= options.duplicate_tolerance_rad) {
            duplicate = true;
            break;
          }
        }
        if (!duplicate) result.solutions.push_back(q);
        int j = 5;
        while (j >= 0 && ++idx[j] == ncand[j]) idx[j--] = 0;
        if (j < 0) break;
      }
    }
  }
  if (result.solutions.empty()) {
    result.status = any_branch ? IkStatus::kOutsideLimits : IkStatus::kUnreachable;
    return;
  }
  result.status = IkStatus::kSuccess;
  // Sort by distance to the seed; ties broken lexicographically so that the order is a total
  // order (identical on every standard library).
  std::sort(result.solutions.begin(), result.solutions.end(),
            [&q_seed](const ArmQ& a, const ArmQ& b) {
              const double da = (a - q_seed).squaredNorm();
              const double db = (b - q_seed).squaredNorm();
              if (da != db) return da < db;
              for (int j = 0; j < 6; ++j) {
                if (a[j] != b[j]) return a[j] < b[j];
              }
              return false;
            });
}

}  // namespace rebarcell::kinematics
