#pragma once
// The analytic IK as it was before the speed-up of issue 3 (commit 2b21ff7, core/kinematics/
// opw_ik.cc), kept verbatim as the reference: tests check that the current SolveOpwIk returns
// bit-for-bit the same solutions in the same order, so that the optimisation changed no result.
// Test-only; not built into the library.

#include <algorithm>
#include <cmath>
#include <numbers>

#include "core/kinematics/opw_ik.h"

namespace rebarcell::kinematics::testing {

namespace reference_detail {

constexpr double kPi = std::numbers::pi;
constexpr double kTwoPi = 2.0 * std::numbers::pi;

// Wraps to [-pi, pi). The common case (within a few turns) avoids fmod.
inline double Wrap(double a) {
  if (a >= -kPi && a < kPi) return a;
  if (a >= kPi && a < 3.0 * kPi) {
    const double w = a - kTwoPi;
    return w < -kPi ? -kPi : (w >= kPi ? w - kTwoPi : w);
  }
  if (a < -kPi && a >= -3.0 * kPi) {
    const double w = a + kTwoPi;
    return w >= kPi ? w - kTwoPi : (w < -kPi ? -kPi : w);
  }
  double w = std::fmod(a + kPi, kTwoPi);
  if (w < 0) w += kTwoPi;
  return w - kPi;
}

// acos of x when |x| <= 1 (up to rounding: |x| <= 1 + 1e-14 is clamped); NaN otherwise.
inline double SafeAcos(double x) {
  if (x > 1.0) return x <= 1.0 + 1e-14 ? 0.0 : std::nan("");
  if (x < -1.0) return x >= -1.0 - 1e-14 ? kPi : std::nan("");
  return std::acos(x);
}

inline Eigen::Matrix3d Rz(double a) {
  const double c = std::cos(a), s = std::sin(a);
  Eigen::Matrix3d R;
  R << c, -s, 0, s, c, 0, 0, 0, 1;
  return R;
}
inline Eigen::Matrix3d Ry(double a) {
  const double c = std::cos(a), s = std::sin(a);
  Eigen::Matrix3d R;
  R << c, 0, s, 0, 1, 0, -s, 0, c;
  return R;
}

inline bool FinitePose(const geometry::RigidTransform& X) {
  return X.rotation().allFinite() && X.translation().allFinite();
}

inline bool Orthonormal(const Eigen::Matrix3d& R) {
  return (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() <= 1e-6 &&
         R.determinant() > 0.0;
}

}  // namespace reference_detail

using namespace reference_detail;

inline void ReferenceSolveOpwIk(const OpwArm& arm, const geometry::RigidTransform& X_BaseTool0,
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

  // Base solutions (joint values wrapped to [-pi, pi)), at most 8.
  double base_q[8][6];
  int nbase = 0;
  bool any_branch = false;
  for (int bi = 0; bi < 4; ++bi) {
    const ArmBranch& br = branches[bi];
    if (!br.valid) continue;
    any_branch = true;
    // Wrist: M = R_03^T R = Rz(t4) Ry(t5) Rz(t6) (ZYZ Euler angles), R_03 = Rz(t1) Ry(t2 + t3).
    const double c1 = std::cos(br.t1), s1 = std::sin(br.t1);
    const double c23 = std::cos(br.t2 + br.t3), s23 = std::sin(br.t2 + br.t3);
    // R_03^T = Ry(-t23) Rz(-t1).
    Eigen::Matrix3d R03T;
    R03T << c23 * c1, c23 * s1, -s23,  //
        -s1, c1, 0.0,                  //
        s23 * c1, s23 * s1, c23;
    const Eigen::Matrix3d M = R03T * R;
    const double s5 = std::sqrt(M(0, 2) * M(0, 2) + M(1, 2) * M(1, 2));
    const double t5 = std::atan2(s5, M(2, 2));
    double w[2][3];
    if (s5 < options.wrist_singularity_tolerance) {
      // Wrist singularity: only t4 + t6 (t5 ~ 0) or t4 - t6 (t5 ~ pi) is defined. J4 keeps the
      // seed's value and t6 follows exactly from the remaining rotation N = Ry(t5)^T Rz(t4)^T M.
      result.wrist_singular = true;
      const double t4s[2] = {seed_theta[3], seed_theta[3] + kPi};
      const double t5s[2] = {t5, -t5};
      for (int k = 0; k < 2; ++k) {
        const Eigen::Matrix3d N = Ry(t5s[k]).transpose() * Rz(t4s[k]).transpose() * M;
        w[k][0] = t4s[k];
        w[k][1] = t5s[k];
        w[k][2] = std::atan2(N(1, 0), N(0, 0));
      }
    } else {
      const double t4 = std::atan2(M(1, 2), M(0, 2));
      const double t6 = std::atan2(M(2, 1), -M(2, 0));
      w[0][0] = t4;
      w[0][1] = t5;
      w[0][2] = t6;
      w[1][0] = t4 + kPi;
      w[1][1] = -t5;
      w[1][2] = t6 + kPi;
    }
    for (const auto& wk : w) {
      const double theta[6] = {br.t1, br.t2, br.t3, wk[0], wk[1], wk[2]};
      double* q = base_q[nbase];
      for (int j = 0; j < 6; ++j) q[j] = Wrap((theta[j] + p.offsets_rad[j]) * p.signs[j]);
      // Coinciding branches (at the elbow/shoulder boundaries) count once; compare angles
      // modulo 2 pi.
      bool duplicate = false;
      for (int o = 0; o < nbase && !duplicate; ++o) {
        bool same = true;
        for (int j = 0; j < 6 && same; ++j) {
          // Both in [-pi, pi): the difference modulo 2 pi is d, d - 2 pi or d + 2 pi.
          const double d = std::abs(base_q[o][j] - q[j]);
          same = std::min(d, kTwoPi - d) <= options.duplicate_tolerance_rad;
        }
        duplicate = same;
      }
      if (!duplicate) ++nbase;
    }
  }
  // Every +-2 pi variant within the limits of each base solution (distinct by construction).
  for (int bi = 0; bi < nbase; ++bi) {
    double cand[6][3];
    int ncand[6];
    bool feasible = true;
    for (int j = 0; j < 6 && feasible; ++j) {
      const double qj = base_q[bi][j];
      ncand[j] = 0;
      const double opts[3] = {qj, qj - kTwoPi, qj + kTwoPi};
      const int nopt = options.include_2pi_variants ? 3 : 1;
      for (int m = 0; m < nopt; ++m) {
        if (opts[m] >= arm.lower_rad[j] && opts[m] <= arm.upper_rad[j]) cand[j][ncand[j]++] = opts[m];
      }
      feasible = ncand[j] > 0;
    }
    if (!feasible) continue;
    int idx[6] = {0, 0, 0, 0, 0, 0};
    for (;;) {
      ArmQ q;
      for (int j = 0; j < 6; ++j) q[j] = cand[j][idx[j]];
      result.solutions.push_back(q);
      int j = 5;
      while (j >= 0 && ++idx[j] == ncand[j]) idx[j--] = 0;
      if (j < 0) break;
    }
  }
  if (result.solutions.empty()) {
    result.status = any_branch ? IkStatus::kOutsideLimits : IkStatus::kUnreachable;
    return;
  }
  result.status = IkStatus::kSuccess;
  // Sort by distance to the seed; ties broken lexicographically so that the order is a total
  // order (identical on every standard library). Insertion sort: at most a few dozen entries.
  auto& sol = result.solutions;
  const std::size_t n = sol.size();
  double dist[128];
  const bool small = n <= 128;
  auto less = [&](const ArmQ& a, double da, const ArmQ& b, double db) {
    if (da != db) return da < db;
    for (int j = 0; j < 6; ++j) {
      if (a[j] != b[j]) return a[j] < b[j];
    }
    return false;
  };
  if (small) {
    for (std::size_t i = 0; i < n; ++i) dist[i] = (sol[i] - q_seed).squaredNorm();
    for (std::size_t i = 1; i < n; ++i) {
      const ArmQ qi = sol[i];
      const double di = dist[i];
      std::size_t k = i;
      while (k > 0 && less(qi, di, sol[k - 1], dist[k - 1])) {
        sol[k] = sol[k - 1];
        dist[k] = dist[k - 1];
        --k;
      }
      sol[k] = qi;
      dist[k] = di;
    }
  } else {
    std::sort(sol.begin(), sol.end(), [&](const ArmQ& a, const ArmQ& b) {
      return less(a, (a - q_seed).squaredNorm(), b, (b - q_seed).squaredNorm());
    });
  }
}

}  // namespace rebarcell::kinematics::testing
