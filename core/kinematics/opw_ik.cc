#include "core/kinematics/opw_ik.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace rebarcell::kinematics {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kTwoPi = 2.0 * std::numbers::pi;

// Wraps to [-pi, pi). The common case (within a few turns) avoids fmod.
double Wrap(double a) {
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

namespace {

// The base solutions of a pose (at most 8, joint values wrapped to [-pi, pi)), before limits.
struct BaseSolutions {
  double q[8][6];
  int n = 0;
  bool any_branch = false;
  bool wrist_singular = false;
};

// Position and wrist parts of the OPW solution (paper, section 3.2). Returns false when the
// wrist centre is out of reach (no branch).
bool SolveBase(const OpwArm& arm, const geometry::RigidTransform& X_BaseTool0, const ArmQ& q_seed,
               const IkOptions& options, BaseSolutions& out) {
  const OpwParameters& p = arm.params;
  const Eigen::Matrix3d& R = X_BaseTool0.rotation();
  const Eigen::Vector3d C = X_BaseTool0.translation() - p.c4 * R.col(2);

  // Seed in OPW angles (for the shoulder and wrist singularities).
  double seed_theta[6];
  for (int i = 0; i < 6; ++i) seed_theta[i] = p.signs[i] * q_seed[i] - p.offsets_rad[i];

  const double cx0 = C.x(), cy0 = C.y(), cz0 = C.z();
  const double rho2 = cx0 * cx0 + cy0 * cy0 - p.b * p.b;
  if (!(rho2 >= 0.0)) return false;  // the wrist centre is inside the lateral offset cylinder
  const double nx1 = std::sqrt(rho2) - p.a1;
  const double dz = cz0 - p.c1;
  const double s1_2 = nx1 * nx1 + dz * dz;
  const double s2_2 = (nx1 + 2.0 * p.a1) * (nx1 + 2.0 * p.a1) + dz * dz;
  const double k_2 = p.a2 * p.a2 + p.c3 * p.c3;
  const double k = std::sqrt(k_2);
  const double s1 = std::sqrt(s1_2), s2 = std::sqrt(s2_2);

  // With a1 = 0 (the IRB 1200) both shoulder branches have the same triangle: s2_2 == s1_2
  // exactly (nx1 + 2 a1 == nx1 in floating point), so the second pair of acos and the atan2 of
  // tmp4 would return the same values; they are reused instead of recomputed.
  const bool same_triangle = p.a1 == 0.0;
  // Reachability first: the elbow angles (tmp5, tmp7).
  const double tmp5 = SafeAcos((s1_2 - p.c2 * p.c2 - k_2) / (2.0 * p.c2 * k));
  const double tmp7 = same_triangle ? tmp5 : SafeAcos((s2_2 - p.c2 * p.c2 - k_2) / (2.0 * p.c2 * k));
  const double tmp1 = s1 > 0 && !std::isnan(tmp5)
                          ? SafeAcos((s1_2 + p.c2 * p.c2 - k_2) / (2.0 * s1 * p.c2))
                          : std::nan("");
  const double tmp3 = same_triangle ? tmp1
                      : s2 > 0 && !std::isnan(tmp7)
                          ? SafeAcos((s2_2 + p.c2 * p.c2 - k_2) / (2.0 * s2 * p.c2))
                          : std::nan("");
  const bool ok_i = !std::isnan(tmp1) && !std::isnan(tmp5);
  const bool ok_ii = !std::isnan(tmp3) && !std::isnan(tmp7);
  if (!ok_i && !ok_ii) return false;  // kUnreachable

  double theta1_i, theta1_ii;
  if (std::sqrt(cx0 * cx0 + cy0 * cy0) < 1e-12) {
    // Shoulder singularity: the wrist centre is on the J1 axis; any J1 works, keep the seed's.
    theta1_i = seed_theta[0];
    theta1_ii = seed_theta[0] - kPi;
  } else {
    const double base = std::atan2(cy0, cx0);
    // atan2(+-0, x > 0) is exactly 0: no call for arms without lateral offset (b = 0).
    const double lateral = p.b == 0.0 && nx1 + p.a1 > 0.0 ? 0.0 : std::atan2(p.b, nx1 + p.a1);
    theta1_i = base - lateral;
    theta1_ii = base + lateral - kPi;
  }
  const double tmp2 = std::atan2(nx1, dz);
  const double tmp4 = same_triangle ? tmp2 : std::atan2(nx1 + 2.0 * p.a1, dz);
  // atan2(a2, c3) depends on the arm only: remembered per thread for the last arm seen.
  thread_local double cached_a2 = std::numeric_limits<double>::quiet_NaN();
  thread_local double cached_c3 = std::numeric_limits<double>::quiet_NaN();
  thread_local double cached_tmp6 = 0.0;
  if (!(p.a2 == cached_a2 && p.c3 == cached_c3) ||
      std::signbit(p.a2) != std::signbit(cached_a2) || std::signbit(p.c3) != std::signbit(cached_c3)) {
    cached_tmp6 = std::atan2(p.a2, p.c3);
    cached_a2 = p.a2;
    cached_c3 = p.c3;
  }
  const double tmp6 = cached_tmp6;

  struct ArmBranch {
    double t1, t2, t3;
    bool valid;
  };
  const ArmBranch branches[4] = {
      {theta1_i, -tmp1 + tmp2, tmp5 - tmp6, ok_i},
      {theta1_i, tmp1 + tmp2, -tmp5 - tmp6, ok_i},
      {theta1_ii, -tmp3 - tmp4, tmp7 - tmp6, ok_ii},
      {theta1_ii, tmp3 - tmp4, -tmp7 - tmp6, ok_ii},
  };
  // cos and sin of J1 once per shoulder branch (two arm branches share each).
  double c1s[2] = {0, 0}, s1s[2] = {0, 0};
  if (ok_i) {
    c1s[0] = std::cos(theta1_i);
    s1s[0] = std::sin(theta1_i);
  }
  if (ok_ii) {
    c1s[1] = std::cos(theta1_ii);
    s1s[1] = std::sin(theta1_ii);
  }

  // J1..J3 of each arm branch, wrapped (the same for both wrist solutions of the branch), and
  // whether they can be within the limits (directly or by a 2 pi variant, as the caller
  // enumerates them). A branch whose J1..J3 cannot is dropped by the caller whatever its wrist,
  // so its wrist angles (three atan2) are not computed -- unless its J1..J3 are within the
  // duplicate tolerance of another branch's, where its solutions could make a later one a
  // duplicate: then every wrist is computed, as before.
  double arm_q[4][3];
  bool arm_feasible[4];
  for (int bi = 0; bi < 4; ++bi) {
    const ArmBranch& br = branches[bi];
    if (!br.valid) continue;
    const double theta_arm[3] = {br.t1, br.t2, br.t3};
    arm_feasible[bi] = true;
    for (int j = 0; j < 3; ++j) {
      const double qj = Wrap((theta_arm[j] + p.offsets_rad[j]) * p.signs[j]);
      arm_q[bi][j] = qj;
      const double lo = arm.lower_rad[j], hi = arm.upper_rad[j];
      const double minus = qj - kTwoPi, plus = qj + kTwoPi;
      const bool in = (qj >= lo && qj <= hi) ||
                      (options.include_2pi_variants && ((minus >= lo && minus <= hi) || (plus >= lo && plus <= hi)));
      arm_feasible[bi] = arm_feasible[bi] && in;
    }
  }
  auto close = [&options](double x, double y) {
    const double d = std::abs(x - y);
    return std::min(d, kTwoPi - d) <= options.duplicate_tolerance_rad;
  };
  bool skip_infeasible = true;
  for (int a = 0; a < 4; ++a) {
    for (int b = 0; b < 4; ++b) {
      if (a == b || !branches[a].valid || !branches[b].valid || arm_feasible[a]) continue;
      if (close(arm_q[a][0], arm_q[b][0]) && close(arm_q[a][1], arm_q[b][1]) && close(arm_q[a][2], arm_q[b][2])) {
        skip_infeasible = false;
      }
    }
  }

  out.n = 0;
  out.any_branch = false;
  out.wrist_singular = false;
  for (int bi = 0; bi < 4; ++bi) {
    const ArmBranch& br = branches[bi];
    if (!br.valid) continue;
    out.any_branch = true;
    const bool wrist_needed = arm_feasible[bi] || !skip_infeasible;
    // Wrist: M = R_03^T R = Rz(t4) Ry(t5) Rz(t6) (ZYZ Euler angles), R_03 = Rz(t1) Ry(t2 + t3).
    const double c1 = c1s[bi / 2], s1 = s1s[bi / 2];
    const double t23 = br.t2 + br.t3;
    const double c23 = std::cos(t23), s23 = std::sin(t23);
    // R_03^T = Ry(-t23) Rz(-t1).
    Eigen::Matrix3d R03T;
    R03T << c23 * c1, c23 * s1, -s23,  //
        -s1, c1, 0.0,                  //
        s23 * c1, s23 * s1, c23;
    // Only five entries of M = R03T * R are needed off the singularity: computed with exactly
    // the operations (and their order) of Eigen's 3x3 product, so the values are the same bits:
    // rows 0 and 1 as (x0 + x1) + x2, row 2 as x0 + (x1 + x2).
    const double m02 = (R03T(0, 0) * R(0, 2) + R03T(0, 1) * R(1, 2)) + R03T(0, 2) * R(2, 2);
    const double m12 = (R03T(1, 0) * R(0, 2) + R03T(1, 1) * R(1, 2)) + R03T(1, 2) * R(2, 2);
    const double m22 = R03T(2, 0) * R(0, 2) + (R03T(2, 1) * R(1, 2) + R03T(2, 2) * R(2, 2));
    const double s5 = std::sqrt(m02 * m02 + m12 * m12);
    if (!wrist_needed) {
      // Only the singularity flag is reported for a branch outside the limits.
      out.wrist_singular = out.wrist_singular || s5 < options.wrist_singularity_tolerance;
      continue;
    }
    const double t5 = std::atan2(s5, m22);
    double w[2][3];
    if (s5 < options.wrist_singularity_tolerance) {
      const Eigen::Matrix3d M = R03T * R;
      // Wrist singularity: only t4 + t6 (t5 ~ 0) or t4 - t6 (t5 ~ pi) is defined. J4 keeps the
      // seed's value and t6 follows exactly from the remaining rotation N = Ry(t5)^T Rz(t4)^T M.
      out.wrist_singular = true;
      const double t4s[2] = {seed_theta[3], seed_theta[3] + kPi};
      const double t5s[2] = {t5, -t5};
      for (int kk = 0; kk < 2; ++kk) {
        const Eigen::Matrix3d N = Ry(t5s[kk]).transpose() * Rz(t4s[kk]).transpose() * M;
        w[kk][0] = t4s[kk];
        w[kk][1] = t5s[kk];
        w[kk][2] = std::atan2(N(1, 0), N(0, 0));
      }
    } else {
      const double m20 = R03T(2, 0) * R(0, 0) + (R03T(2, 1) * R(1, 0) + R03T(2, 2) * R(2, 0));
      const double m21 = R03T(2, 0) * R(0, 1) + (R03T(2, 1) * R(1, 1) + R03T(2, 2) * R(2, 1));
      const double t4 = std::atan2(m12, m02);
      const double t6 = std::atan2(m21, -m20);
      w[0][0] = t4;
      w[0][1] = t5;
      w[0][2] = t6;
      w[1][0] = t4 + kPi;
      w[1][1] = -t5;
      w[1][2] = t6 + kPi;
    }
    const double* q_arm = arm_q[bi];
    for (const auto& wk : w) {
      double* q = out.q[out.n];
      for (int j = 0; j < 3; ++j) q[j] = q_arm[j];
      for (int j = 3; j < 6; ++j) q[j] = Wrap((wk[j - 3] + p.offsets_rad[j]) * p.signs[j]);
      // Coinciding branches (at the elbow/shoulder boundaries) count once; compare angles
      // modulo 2 pi.
      bool duplicate = false;
      for (int o = 0; o < out.n && !duplicate; ++o) {
        // Joints in the order that tells solutions apart soonest (J4 first: the two wrist
        // solutions of a branch differ by pi there; then J2, which differs between elbow
        // branches); the answer does not depend on the order.
        bool same = true;
        for (const int j : {3, 1, 4, 5, 2, 0}) {
          // Both in [-pi, pi): the difference modulo 2 pi is d, d - 2 pi or d + 2 pi.
          const double d = std::abs(out.q[o][j] - q[j]);
          same = std::min(d, kTwoPi - d) <= options.duplicate_tolerance_rad;
          if (!same) break;
        }
        duplicate = same;
      }
      if (!duplicate) ++out.n;
    }
  }
  return true;
}

// The values of one joint of one base solution that are within the limits (q, then q - 2 pi,
// then q + 2 pi; the first n), each with its squared difference to the seed's value.
struct JointValues {
  double v[3];
  double t[3];
  int n;
};

// Solutions up to this many are enumerated and sorted on the stack (the IRB 1200 has at most
// 8 x 2 x 3 = 48: J4 has two turns' worth of range, J6 three); more go to the heap.
constexpr int kStackSolutions = 64;

// Lexicographic order of two joint vectors (the tie-break of equal distances).
bool LexLess(const double* a, const double* b) {
  for (int j = 0; j < 6; ++j) {
    if (a[j] != b[j]) return a[j] < b[j];
  }
  return false;
}

}  // namespace

void SolveOpwIk(const OpwArm& arm, const geometry::RigidTransform& X_BaseTool0,
                const ArmQ& q_seed, const IkOptions& options, IkResult& result) {
  result.solutions.clear();
  result.wrist_singular = false;
  result.status = IkStatus::kUnreachable;
  if (!FinitePose(X_BaseTool0) || !Orthonormal(X_BaseTool0.rotation()) || !q_seed.allFinite()) {
    result.status = IkStatus::kInvalidInput;
    return;
  }
  BaseSolutions base;
  if (!SolveBase(arm, X_BaseTool0, q_seed, options, base)) return;  // kUnreachable
  result.wrist_singular = base.wrist_singular;

  // Every +-2 pi variant within the limits of each base solution (distinct by construction):
  // per joint the values within limits, without data-dependent branches.
  JointValues jv[8][6];
  int count[8];
  int total = 0;
  // Base values are in [-pi, pi), so q - 2 pi < -pi and q + 2 pi >= pi: a joint whose limits
  // stay inside (-pi + 1e-6, pi - 1e-6) can never take a variant (J1, J2, J3 and J5 of the IRB
  // 1200), and its variants are not computed. The margin only makes the test conservative.
  bool minus_possible[6], plus_possible[6];
  for (int j = 0; j < 6; ++j) {
    minus_possible[j] = options.include_2pi_variants && arm.lower_rad[j] < -kPi + 1e-6;
    plus_possible[j] = options.include_2pi_variants && arm.upper_rad[j] > kPi - 1e-6;
  }
  for (int bi = 0; bi < base.n; ++bi) {
    int c = 1;
    for (int j = 0; j < 6; ++j) {
      JointValues& x = jv[bi][j];
      const double lo = arm.lower_rad[j], hi = arm.upper_rad[j];
      const double qj = base.q[bi][j];
      if (!minus_possible[j] && !plus_possible[j]) {
        const double dq = qj - q_seed[j];
        x.v[0] = qj;
        x.t[0] = dq * dq;
        x.n = static_cast<int>(qj >= lo) & static_cast<int>(qj <= hi);
        c *= x.n;
        if (c == 0) break;  // outside the limits: the rest of this base solution is not needed
        continue;
      }
      const double minus = qj - kTwoPi, plus = qj + kTwoPi;
      const double dq = qj - q_seed[j], dm = minus - q_seed[j], dp = plus - q_seed[j];
      x.v[0] = qj;
      x.t[0] = dq * dq;
      int n = static_cast<int>(qj >= lo) & static_cast<int>(qj <= hi);
      x.v[n] = minus;
      x.t[n] = dm * dm;
      n += static_cast<int>(minus_possible[j]) & static_cast<int>(minus >= lo) & static_cast<int>(minus <= hi);
      x.v[n] = plus;
      x.t[n] = dp * dp;
      n += static_cast<int>(plus_possible[j]) & static_cast<int>(plus >= lo) & static_cast<int>(plus <= hi);
      x.n = n;
      c *= n;
    }
    count[bi] = c;
    total += c;
  }
  if (total == 0) {
    result.status = base.any_branch ? IkStatus::kOutsideLimits : IkStatus::kUnreachable;
    return;
  }
  result.status = IkStatus::kSuccess;

  // Solutions and their squared distances to the seed in fixed-capacity buffers (heap only
  // beyond kStackSolutions). The distance is summed in the order Eigen's
  // (q - q_seed).squaredNorm() uses for a 6-vector with SSE2 packets,
  // (t0 + (t2 + t4)) + (t1 + (t3 + t5)), so that it is bit-for-bit the distance the solver used
  // before (tests/core/kinematics/opw_ik_reference.h checks the results).
  double stack_sol[kStackSolutions][6];
  double stack_dist[kStackSolutions + 1];  // + 1: padding for the paired comparisons
  int stack_rank[kStackSolutions];
  std::vector<double> heap;
  std::vector<int> heap_rank;
  double(*sol)[6] = stack_sol;
  double* dist = stack_dist;
  int* rank = stack_rank;
  if (total > kStackSolutions) {
    heap.resize(static_cast<std::size_t>(total) * 7);
    heap_rank.resize(static_cast<std::size_t>(total));
    sol = reinterpret_cast<double(*)[6]>(heap.data());
    dist = heap.data() + static_cast<std::size_t>(total) * 6;
    rank = heap_rank.data();
  }
  int n = 0;
  for (int bi = 0; bi < base.n; ++bi) {
    if (count[bi] == 0) continue;
    const JointValues* x = jv[bi];
    for (int i0 = 0; i0 < x[0].n; ++i0) {
      for (int i1 = 0; i1 < x[1].n; ++i1) {
        for (int i2 = 0; i2 < x[2].n; ++i2) {
          for (int i4 = 0; i4 < x[4].n; ++i4) {
            const double even = x[0].t[i0] + (x[2].t[i2] + x[4].t[i4]);
            for (int i3 = 0; i3 < x[3].n; ++i3) {
              const double odd13 = x[3].t[i3];
              for (int i5 = 0; i5 < x[5].n; ++i5) {
                dist[n] = even + (x[1].t[i1] + (odd13 + x[5].t[i5]));
                double* q = sol[n];
                q[0] = x[0].v[i0];
                q[1] = x[1].v[i1];
                q[2] = x[2].v[i2];
                q[3] = x[3].v[i3];
                q[4] = x[4].v[i4];
                q[5] = x[5].v[i5];
                ++n;
              }
            }
          }
        }
      }
    }
  }
  // Sorted by distance to the seed, ties broken lexicographically, so that the order is a total
  // order (identical on every standard library). The rank of each solution is the number of
  // solutions before it: counted without branches when every distance is distinct (the rule),
  // by the full comparison otherwise (identical solutions, possible only with a negative
  // duplicate tolerance, keep their enumeration order).
  auto before = [&](int b, int a) {
    if (dist[b] != dist[a]) return dist[b] < dist[a];
    if (LexLess(sol[b], sol[a])) return true;
    return !LexLess(sol[a], sol[b]) && b < a;
  };
  if (n > kStackSolutions) {
    std::vector<int> order(static_cast<std::size_t>(n));
    for (int a = 0; a < n; ++a) order[static_cast<std::size_t>(a)] = a;
    std::sort(order.begin(), order.end(), before);
    for (int r = 0; r < n; ++r) rank[order[static_cast<std::size_t>(r)]] = r;
  }
  bool distinct = true;
  if (n <= kStackSolutions) {
    std::uint64_t seen = 0;
#if defined(__SSE2__)
    // Two comparisons per instruction; the buffer is padded with +inf (never less).
    for (int a = n; a < ((n + 1) & ~1); ++a) dist[a] = std::numeric_limits<double>::infinity();
    for (int a = 0; a < n; ++a) {
      const __m128d da = _mm_set1_pd(dist[a]);
      __m128i acc = _mm_setzero_si128();
      for (int b = 0; b < n; b += 2) {
        acc = _mm_sub_epi64(acc, _mm_castpd_si128(_mm_cmplt_pd(_mm_loadu_pd(dist + b), da)));
      }
      const int less = static_cast<int>(_mm_cvtsi128_si64(acc) + _mm_cvtsi128_si64(_mm_unpackhi_epi64(acc, acc)));
      rank[a] = less;
      seen |= std::uint64_t{1} << less;
    }
#else
    // Distances are finite and >= +0, so their bit patterns order like the values.
    std::uint64_t key[kStackSolutions];
    for (int a = 0; a < n; ++a) key[a] = std::bit_cast<std::uint64_t>(dist[a]);
    for (int a = 0; a < n; ++a) {
      int less = 0;
      const std::uint64_t ka = key[a];
      for (int b = 0; b < n; ++b) less += static_cast<int>(key[b] < ka);
      rank[a] = less;
      seen |= std::uint64_t{1} << less;
    }
#endif
    // Distinct distances give distinct ranks; equal ones share a rank.
    distinct = std::popcount(seen) == n;
  }
  if (!distinct) {
    for (int a = 0; a < n; ++a) {
      int r = 0;
      for (int b = 0; b < n; ++b) r += static_cast<int>(before(b, a));
      rank[a] = r;
    }
  }
  result.solutions.resize(static_cast<std::size_t>(n));
  for (int a = 0; a < n; ++a) {
    result.solutions[static_cast<std::size_t>(rank[a])] = Eigen::Map<const ArmQ, Eigen::Unaligned>(sol[a]);
  }
}

}  // namespace rebarcell::kinematics
