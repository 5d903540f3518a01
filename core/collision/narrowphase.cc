#include "core/collision/narrowphase.h"

#include <algorithm>
#include <array>
#include <cmath>

namespace rebarcell::collision {
namespace {

double Clamp01(double x) { return x < 0.0 ? 0.0 : (x > 1.0 ? 1.0 : x); }

// Squared distance from point p to the box [-half, half].
double PointBoxSquared(const Eigen::Vector3d& p, const Eigen::Vector3d& half) {
  double f = 0.0;
  for (int k = 0; k < 3; ++k) {
    const double e = std::abs(p[k]) - half[k];
    if (e > 0.0) f += e * e;
  }
  return f;
}

Eigen::Vector3d ClampToBox(const Eigen::Vector3d& p, const Eigen::Vector3d& half) {
  return p.cwiseMax(-half).cwiseMin(half);
}

}  // namespace

SegmentClosest ClosestSegmentSegment(const Eigen::Vector3d& a0, const Eigen::Vector3d& a1,
                                     const Eigen::Vector3d& b0, const Eigen::Vector3d& b1) {
  // Ericson, Real-Time Collision Detection, §5.1.9 (ClosestPtSegmentSegment).
  constexpr double kEpsSq = 1e-30;
  const Eigen::Vector3d d1 = a1 - a0;
  const Eigen::Vector3d d2 = b1 - b0;
  const Eigen::Vector3d r = a0 - b0;
  const double a = d1.squaredNorm();
  const double e = d2.squaredNorm();
  const double f = d2.dot(r);
  double s = 0.0;
  double t = 0.0;
  if (a <= kEpsSq && e <= kEpsSq) {
    s = t = 0.0;
  } else if (a <= kEpsSq) {
    s = 0.0;
    t = Clamp01(f / e);
  } else {
    const double c = d1.dot(r);
    if (e <= kEpsSq) {
      t = 0.0;
      s = Clamp01(-c / a);
    } else {
      const double b = d1.dot(d2);
      const double denom = std::max(0.0, a * e - b * b);
      // Relative test for parallel segments: denom = a e sin^2(angle).
      s = denom > 1e-20 * a * e ? Clamp01((b * f - c * e) / denom) : 0.0;
      t = (b * s + f) / e;
      if (t < 0.0) {
        t = 0.0;
        s = Clamp01(-c / a);
      } else if (t > 1.0) {
        t = 1.0;
        s = Clamp01((b - c) / a);
      }
    }
  }
  SegmentClosest out;
  out.s = s;
  out.t = t;
  out.c_a = a0 + d1 * s;
  out.c_b = b0 + d2 * t;
  out.distance_m = (out.c_a - out.c_b).norm();
  return out;
}

SegmentClosest ClosestSegmentBox(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1,
                                 const Eigen::Vector3d& half) {
  const Eigen::Vector3d u = p1 - p0;
  // Breakpoints: parameters where a coordinate crosses a face plane, inside (0, 1).
  std::array<double, 8> ts{};
  int n = 0;
  ts[n++] = 0.0;
  for (int k = 0; k < 3; ++k) {
    if (u[k] == 0.0) continue;
    for (const double plane : {-half[k], half[k]}) {
      const double t = (plane - p0[k]) / u[k];
      if (t > 0.0 && t < 1.0) ts[n++] = t;
    }
  }
  ts[n++] = 1.0;
  // Insertion sort (at most 8 entries).
  for (int i = 1; i < n; ++i) {
    const double x = ts[i];
    int j = i - 1;
    while (j >= 0 && ts[j] > x) {
      ts[j + 1] = ts[j];
      --j;
    }
    ts[j + 1] = x;
  }

  double best_t = 0.0;
  double best_f = PointBoxSquared(p0, half);
  auto consider = [&](double t) {
    const double f = PointBoxSquared(p0 + t * u, half);
    if (f < best_f) {
      best_f = f;
      best_t = t;
    }
  };
  consider(1.0);
  for (int i = 0; i + 1 < n; ++i) {
    const double lo = ts[i];
    const double hi = ts[i + 1];
    consider(hi);
    if (hi <= lo) continue;
    // On this piece every coordinate stays on one side of its slab: f is one quadratic.
    const double mid = 0.5 * (lo + hi);
    double alpha = 0.0;
    double beta = 0.0;
    for (int k = 0; k < 3; ++k) {
      const double x = p0[k] + mid * u[k];
      double offset = 0.0;
      if (x > half[k]) {
        offset = p0[k] - half[k];
      } else if (x < -half[k]) {
        offset = p0[k] + half[k];
      } else {
        continue;
      }
      alpha += u[k] * u[k];
      beta += 2.0 * u[k] * offset;
    }
    if (alpha > 0.0) consider(std::clamp(-beta / (2.0 * alpha), lo, hi));
  }
  SegmentClosest out;
  out.s = best_t;
  out.t = 0.0;
  out.c_a = p0 + best_t * u;
  out.c_b = ClampToBox(out.c_a, half);
  out.distance_m = std::sqrt(best_f);
  return out;
}

}  // namespace rebarcell::collision
