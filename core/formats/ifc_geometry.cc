#include "core/formats/ifc_geometry.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <Eigen/Geometry>

namespace rebarcell::formats::internal {

using Eigen::Vector3d;

double CurvePiece::length() const { return arc ? radius * angle : (p1 - p0).norm(); }

Vector3d CurvePiece::PointAt(double f) const {
  if (!arc) return p0 + f * (p1 - p0);
  if (f >= 1.0) return p1;
  return centre + Eigen::AngleAxisd(f * angle, axis) * (p0 - centre);
}

std::optional<double> Affine::UniformScale() const {
  const Eigen::Matrix3d M = A.transpose() * A;
  const double s2 = M.trace() / 3.0;
  if (!(s2 > 0.0) || !std::isfinite(s2)) return std::nullopt;
  if ((M - s2 * Eigen::Matrix3d::Identity()).norm() > 1e-9 * s2) return std::nullopt;
  return std::sqrt(s2);
}

std::optional<CurvePiece> ArcThroughPoints(const Vector3d& a, const Vector3d& b, const Vector3d& c) {
  const Vector3d ab = b - a, ac = c - a;
  const Vector3d n = ab.cross(ac);
  const double n2 = n.squaredNorm();
  const double scale2 = std::max(ab.squaredNorm(), ac.squaredNorm());
  if (!(n2 > 1e-18 * scale2 * scale2) || scale2 <= 0.0) return std::nullopt;
  // Circumcentre of triangle a, b, c.
  const Vector3d centre =
      a + (ac.squaredNorm() * n.cross(ab) + ab.squaredNorm() * ac.cross(n)) / (2.0 * n2);
  CurvePiece p;
  p.arc = true;
  p.p0 = a;
  p.p1 = c;
  p.centre = centre;
  p.axis = n.normalized();  // a -> b -> c turns counter-clockwise about n
  p.radius = (a - centre).norm();
  const Vector3d u = (a - centre).normalized();
  const Vector3d w = (c - centre).normalized();
  double ang = std::atan2(u.cross(w).dot(p.axis), u.dot(w));
  if (ang <= 0.0) ang += 2.0 * std::numbers::pi;
  p.angle = ang;
  return p;
}

CurvePiece Reversed(const CurvePiece& p, double u_total) {
  CurvePiece r = p;
  r.p0 = p.p1;
  r.p1 = p.p0;
  if (p.arc) r.axis = -p.axis;
  r.u0 = u_total - p.u1;
  r.u1 = u_total - p.u0;
  return r;
}

double ParamEnd(const CurvePath& path) { return path.empty() ? 0.0 : path.back().u1; }

double PathLength(const CurvePath& path) {
  double s = 0.0;
  for (const auto& p : path) s += p.length();
  return s;
}

CurvePath TrimPath(const CurvePath& path, double s, double e) {
  CurvePath out;
  for (const auto& p : path) {
    if (p.u1 <= s || p.u0 >= e) continue;
    const double span = p.u1 - p.u0;
    const double f0 = span > 0 ? std::clamp((s - p.u0) / span, 0.0, 1.0) : 0.0;
    const double f1 = span > 0 ? std::clamp((e - p.u0) / span, 0.0, 1.0) : 1.0;
    if (f1 <= f0) continue;
    CurvePiece q = p;
    q.p0 = p.PointAt(f0);
    q.p1 = p.PointAt(f1);
    if (p.arc) q.angle = p.angle * (f1 - f0);
    q.u0 = p.u0 + f0 * span;
    q.u1 = p.u0 + f1 * span;
    out.push_back(q);
  }
  return out;
}

CurvePath Transform(const CurvePath& path, const Affine& X, double chord_error_m) {
  CurvePath out;
  const auto s = X.UniformScale();
  for (const auto& p : path) {
    if (!p.arc) {
      CurvePiece q = p;
      q.p0 = X * p.p0;
      q.p1 = X * p.p1;
      out.push_back(q);
    } else if (s) {
      CurvePiece q = p;
      const Eigen::Matrix3d Q = X.A / *s;
      q.p0 = X * p.p0;
      q.p1 = X * p.p1;
      q.centre = X * p.centre;
      q.axis = (Q.determinant() < 0 ? -1.0 : 1.0) * (Q * p.axis).normalized();
      q.radius = p.radius * *s;
      out.push_back(q);
    } else {
      // Non-uniform map: the arc becomes an ellipse; sample it.
      const double smax = X.A.norm();
      const double r = p.radius * smax;
      const double step = chord_error_m >= r ? std::numbers::pi / 2
                                             : 2.0 * std::acos(1.0 - chord_error_m / r);
      const int n = std::max(1, static_cast<int>(std::ceil(p.angle / step)));
      for (int k = 0; k < n; ++k) {
        CurvePiece q;
        q.p0 = X * p.PointAt(static_cast<double>(k) / n);
        q.p1 = X * p.PointAt(static_cast<double>(k + 1) / n);
        q.u0 = p.u0 + (p.u1 - p.u0) * k / n;
        q.u1 = p.u0 + (p.u1 - p.u0) * (k + 1) / n;
        out.push_back(q);
      }
    }
  }
  return out;
}

geometry::BentPolyline ToBentPolyline(const CurvePath& path, double* max_gap_m) {
  std::vector<Vector3d> v;
  std::vector<double> r;
  double gap = 0.0;
  auto push = [&](const Vector3d& p, double radius) {
    v.push_back(p);
    r.push_back(radius);
  };
  for (std::size_t k = 0; k < path.size(); ++k) {
    const CurvePiece& p = path[k];
    if (v.empty()) {
      push(p.p0, 0.0);
    } else {
      gap = std::max(gap, (p.p0 - v.back()).norm());
      if ((p.p0 - v.back()).norm() > 1e-6) push(p.p0, 0.0);
    }
    if (!p.arc) {
      push(p.p1, 0.0);
      continue;
    }
    if (!(p.angle > 1e-9) || !(p.radius > 0.0)) {
      push(p.p1, 0.0);
      continue;
    }
    // Sub-arcs of at most ~90 deg; an arc a hair over 90 deg stays in one piece.
    const int parts = std::max(1, static_cast<int>(std::ceil(p.angle / (std::numbers::pi / 2) - 1e-3)));
    const double delta = p.angle / parts;
    const double t = p.radius * std::tan(delta / 2);
    // The radius is shrunk by 1e-9 (nanometres) so that fillets which meet exactly (adjacent
    // sub-arcs, arcs joined by a zero-length line) still fit after rounding.
    const double r_fit = p.radius * (1.0 - 1e-9);
    for (int j = 0; j < parts; ++j) {
      const Vector3d q = p.PointAt(static_cast<double>(j) / parts);
      const Vector3d tangent = p.axis.cross(q - p.centre).normalized();
      push(q + t * tangent, r_fit);
    }
    push(p.p1, 0.0);
  }
  if (max_gap_m) *max_gap_m = gap;
  // Drop duplicates and collinear sharp vertices (keeps the geometry identical).
  geometry::BentPolyline out;
  for (std::size_t i = 0; i < v.size(); ++i) {
    // Points within 1 micrometre are one point (exporters' rounding).
    if (!out.vertices.empty() && (v[i] - out.vertices.back()).norm() < 1e-6) {
      out.bend_radius_m.back() = std::max(out.bend_radius_m.back(), r[i]);
      continue;
    }
    out.vertices.push_back(v[i]);
    out.bend_radius_m.push_back(r[i]);
    while (out.vertices.size() >= 3) {
      const std::size_t m = out.vertices.size() - 2;
      if (out.bend_radius_m[m] != 0.0) break;
      // A sharp vertex within 1 micrometre of the chord of its neighbours is noise (exporters'
      // rounding between tangent pieces); dropping it moves the centreline by at most that.
      const Vector3d a = out.vertices[m] - out.vertices[m - 1];
      const Vector3d b = out.vertices[m + 1] - out.vertices[m];
      const Vector3d chord = out.vertices[m + 1] - out.vertices[m - 1];
      if (a.dot(b) <= 0.0 || chord.norm() <= 0.0) break;
      if (a.cross(chord).norm() / chord.norm() > 1e-6) break;
      out.vertices.erase(out.vertices.begin() + static_cast<std::ptrdiff_t>(m));
      out.bend_radius_m.erase(out.bend_radius_m.begin() + static_cast<std::ptrdiff_t>(m));
    }
  }
  if (!out.bend_radius_m.empty()) {
    out.bend_radius_m.front() = 0.0;
    out.bend_radius_m.back() = 0.0;
  }
  return out;
}

model::ShapeKind ClassifyShape(const geometry::BentPolyline& line, double diameter_m) {
  using model::ShapeKind;
  const auto& v = line.vertices;
  const std::size_t n = v.size();
  if (n < 3) return ShapeKind::kStraight;
  // Bends: runs of turning vertices joined by short legs (faceted arcs) count as one bend.
  const double short_leg = std::max(4.0 * diameter_m, 0.02);
  struct Bend {
    double turn = 0.0;
    Vector3d normal = Vector3d::Zero();
  };
  std::vector<Bend> bends;
  double total_turn = 0.0;
  double straight = 0.0;
  double length = 0.0;
  bool open = false;
  for (std::size_t i = 0; i + 1 < n; ++i) {
    const double leg = (v[i + 1] - v[i]).norm();
    length += leg;
    const bool end_leg = (i == 0 || i + 2 == n);
    if (leg > short_leg || end_leg) straight += leg;
    if (i == 0) continue;
    const Vector3d a = (v[i] - v[i - 1]).normalized();
    const Vector3d b = (v[i + 1] - v[i]).normalized();
    const double turn = std::acos(std::clamp(a.dot(b), -1.0, 1.0));
    total_turn += turn;
    const double leg_before = (v[i] - v[i - 1]).norm();
    if (turn < 1e-3) {
      if (leg_before > short_leg) open = false;
      continue;
    }
    if (!open || leg_before > short_leg) {
      bends.push_back({});
      open = true;
    }
    bends.back().turn += turn;
    bends.back().normal += a.cross(b);
  }
  const double deg = std::numbers::pi / 180.0;
  std::vector<Bend> real;
  for (const auto& b : bends) {
    if (b.turn >= 10.0 * deg) real.push_back(b);
  }
  if (real.empty()) return ShapeKind::kStraight;
  // Out-of-plane extent about the plane of the first bend.
  Vector3d normal = real.front().normal;
  double out_of_plane = 0.0;
  if (normal.norm() > 1e-12) {
    normal.normalize();
    for (const auto& p : v) out_of_plane = std::max(out_of_plane, std::abs((p - v[0]).dot(normal)));
  }
  const bool planar = out_of_plane <= std::max(3.0 * diameter_m, 0.02);
  if (total_turn >= 330.0 * deg) {
    const bool mostly_curved = length > 0 && straight < 0.3 * length;
    if (!planar && total_turn >= 540.0 * deg && mostly_curved) return ShapeKind::kHelix;
    if (mostly_curved) return planar ? ShapeKind::kHoop : ShapeKind::kHelix;
    return ShapeKind::kClosedLink;
  }
  if (real.size() == 1) return ShapeKind::kL;
  if (real.size() == 2 && planar) {
    const double sum = real[0].turn + real[1].turn;
    const bool same_sense = real[0].normal.dot(real[1].normal) > 0.0;
    if (same_sense && std::abs(sum - 180.0 * deg) <= 20.0 * deg) return ShapeKind::kU;
  }
  return ShapeKind::kPolyline;
}

}  // namespace rebarcell::formats::internal
