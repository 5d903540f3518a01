#include "core/geometry/segment_distance.h"

#include <algorithm>
#include <cmath>
#include <optional>

#include <Eigen/Geometry>

namespace rebarcell::geometry {
namespace {

double Clamp01(double v) { return std::clamp(v, 0.0, 1.0); }

SegmentClosestPoints Make(const Eigen::Vector3d& p0, const Eigen::Vector3d& d1,
                          const Eigen::Vector3d& q0, const Eigen::Vector3d& d2, double s,
                          double t) {
  SegmentClosestPoints r;
  r.s = s;
  r.t = t;
  r.p = p0 + s * d1;
  r.q = q0 + t * d2;
  r.distance = (r.p - r.q).norm();
  return r;
}

}  // namespace

double ClosestParameterOnSegment(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                 const Eigen::Vector3d& x) {
  const Eigen::Vector3d d = b - a;
  const double dd = d.squaredNorm();
  if (dd <= 0.0) return 0.0;
  return Clamp01((x - a).dot(d) / dd);
}

SegmentClosestPoints ClosestPointsSegmentSegment(const Eigen::Vector3d& p0,
                                                 const Eigen::Vector3d& p1,
                                                 const Eigen::Vector3d& q0,
                                                 const Eigen::Vector3d& q1) {
  const Eigen::Vector3d d1 = p1 - p0;
  const Eigen::Vector3d d2 = q1 - q0;
  const Eigen::Vector3d r = p0 - q0;
  const double a = d1.squaredNorm();
  const double e = d2.squaredNorm();
  const double f = d2.dot(r);
  if (a <= 0.0 && e <= 0.0) return Make(p0, d1, q0, d2, 0.0, 0.0);
  if (a <= 0.0) return Make(p0, d1, q0, d2, 0.0, Clamp01(f / e));
  const double c = d1.dot(r);
  if (e <= 0.0) return Make(p0, d1, q0, d2, Clamp01(-c / a), 0.0);
  const double b = d1.dot(d2);
  const Eigen::Vector3d n = d1.cross(d2);
  const double denom = n.squaredNorm();  // = a e - b^2 without the cancellation

  // Parallel (to rounding): the distance is nearly constant over the overlap of the projections;
  // the middle of the overlap is returned unless an edge of the parameter square is closer
  // (segments that are only nearly parallel).
  std::optional<SegmentClosestPoints> middle;
  if (denom <= 1e-14 * a * e) {
    const double s_q0 = -c / a;
    const double s_q1 = (b - c) / a;
    const double lo = std::max(0.0, std::min(s_q0, s_q1));
    const double hi = std::min(1.0, std::max(s_q0, s_q1));
    if (lo <= hi) {
      const double s = 0.5 * (lo + hi);
      middle = Make(p0, d1, q0, d2, s, Clamp01((b * s + f) / e));
    }
  }

  // Minimum of a convex quadratic over the unit square: the interior critical point when it
  // lies inside, else the best of the four edges (each a clamped 1-D minimum).
  SegmentClosestPoints best;
  bool have = false;
  auto consider = [&](double s, double t) {
    const SegmentClosestPoints cand = Make(p0, d1, q0, d2, s, t);
    if (!have || cand.distance < best.distance) {
      best = cand;
      have = true;
    }
  };
  if (denom > 1e-14 * a * e) {
    // Closest points of the two lines, by Cramer's rule written with cross products.
    const Eigen::Vector3d w = q0 - p0;
    const double s = w.cross(d2).dot(n) / denom;
    const double t = w.cross(d1).dot(n) / denom;
    if (s >= 0.0 && s <= 1.0 && t >= 0.0 && t <= 1.0) consider(s, t);
  }
  consider(0.0, Clamp01(f / e));            // s = 0
  consider(1.0, Clamp01((b + f) / e));      // s = 1
  consider(Clamp01(-c / a), 0.0);           // t = 0
  consider(Clamp01((b - c) / a), 1.0);      // t = 1
  // Polish: exact 1-D minima about the best candidate (only ever lowers the distance; matters
  // for nearly parallel segments, where the line solution is ill-conditioned).
  for (int k = 0; k < 2; ++k) {
    const double t = Clamp01((b * best.s + f) / e);
    consider(Clamp01((b * t - c) / a), t);
    const double s = Clamp01((b * best.t - c) / a);
    consider(s, Clamp01((b * s + f) / e));
  }
  if (middle && middle->distance <= best.distance + 1e-12 * (1.0 + best.distance)) return *middle;
  return best;
}

double SegmentSegmentDistance(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1,
                              const Eigen::Vector3d& q0, const Eigen::Vector3d& q1) {
  return ClosestPointsSegmentSegment(p0, p1, q0, q1).distance;
}

}  // namespace rebarcell::geometry
