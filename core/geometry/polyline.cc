#include "core/geometry/polyline.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

namespace rebarcell::geometry {
namespace {

// Vertices without consecutive duplicates, radii alongside.
BentPolyline Cleaned(const BentPolyline& in) {
  BentPolyline out;
  for (std::size_t i = 0; i < in.vertices.size(); ++i) {
    const double r = i < in.bend_radius_m.size() ? in.bend_radius_m[i] : 0.0;
    if (!out.vertices.empty() && (in.vertices[i] - out.vertices.back()).norm() < 1e-9) continue;
    out.vertices.push_back(in.vertices[i]);
    out.bend_radius_m.push_back(r);
  }
  if (out.vertices.size() < 2) {
    throw std::invalid_argument("centreline needs at least 2 distinct vertices");
  }
  return out;
}

// 0 when a leg has no length (no direction to turn from).
double TurnAngleOf(const std::vector<Eigen::Vector3d>& v, std::size_t i) {
  const Eigen::Vector3d da = v[i] - v[i - 1];
  const Eigen::Vector3d db = v[i + 1] - v[i];
  if (da.norm() < 1e-12 || db.norm() < 1e-12) return 0.0;
  return std::acos(std::clamp(da.normalized().dot(db.normalized()), -1.0, 1.0));
}

// Effective radius per inner vertex after fitting tangent lengths onto the legs. A leg between
// two bends gives each at most half of its length; an end leg gives its whole length.
std::vector<double> EffectiveRadii(const BentPolyline& c, bool* fits) {
  const std::size_t n = c.vertices.size();
  std::vector<double> r(n, 0.0);
  std::vector<double> t(n, 0.0);  // tangent length wanted
  std::vector<double> phi(n, 0.0);
  if (fits) *fits = true;
  for (std::size_t i = 1; i + 1 < n; ++i) {
    phi[i] = TurnAngleOf(c.vertices, i);
    r[i] = std::max(0.0, c.bend_radius_m[i]);
    // Nearly straight-through or reversing bends get no arc (tan blows up at pi).
    if (phi[i] < 1e-9 || phi[i] > std::numbers::pi - 1e-6) r[i] = 0.0;
    t[i] = r[i] * std::tan(phi[i] / 2);
  }
  for (std::size_t i = 1; i + 1 < n; ++i) {
    if (r[i] == 0.0) continue;
    const double leg_before = (c.vertices[i] - c.vertices[i - 1]).norm();
    const double leg_after = (c.vertices[i + 1] - c.vertices[i]).norm();
    const double avail_before = (i == 1) ? leg_before : leg_before * t[i] / (t[i] + t[i - 1]);
    const double avail_after = (i + 2 == n) ? leg_after : leg_after * t[i] / (t[i] + t[i + 1]);
    const double t_max = std::min(avail_before, avail_after);
    if (t[i] > t_max * (1 + 1e-12)) {
      if (fits) *fits = false;
      r[i] = t_max / std::tan(phi[i] / 2);
    }
  }
  return r;
}

}  // namespace

double TurnAngle(const BentPolyline& line, std::size_t i) {
  if (i == 0 || i + 1 >= line.vertices.size()) return 0.0;
  return TurnAngleOf(line.vertices, i);
}

SampledCurve SampleCenterline(const BentPolyline& line, double chord_error_m) {
  const BentPolyline c = Cleaned(line);
  const std::vector<double> r = EffectiveRadii(c, nullptr);
  const std::size_t n = c.vertices.size();
  SampledCurve out;
  auto push = [&out](const Eigen::Vector3d& p) {
    if (!out.points.empty()) {
      const double d = (p - out.points.back()).norm();
      if (d < 1e-12) return;
      out.s.push_back(out.s.back() + d);
    } else {
      out.s.push_back(0.0);
    }
    out.points.push_back(p);
  };
  push(c.vertices.front());
  for (std::size_t i = 1; i + 1 < n; ++i) {
    if (r[i] <= 0.0) {
      push(c.vertices[i]);
      continue;
    }
    const Eigen::Vector3d a = (c.vertices[i] - c.vertices[i - 1]).normalized();
    const Eigen::Vector3d b = (c.vertices[i + 1] - c.vertices[i]).normalized();
    const double phi = TurnAngleOf(c.vertices, i);
    const double t = r[i] * std::tan(phi / 2);
    const Eigen::Vector3d p_start = c.vertices[i] - t * a;
    // Centre of the arc: from p_start towards the inside of the bend.
    Eigen::Vector3d inward = (b - a.dot(b) * a);
    inward.normalize();
    const Eigen::Vector3d centre = p_start + r[i] * inward;
    const Eigen::Vector3d u = (p_start - centre) / r[i];
    const Eigen::Vector3d w = a;  // tangent direction at the start of the arc
    const double max_step =
        chord_error_m >= r[i] ? std::numbers::pi / 2 : 2.0 * std::acos(1.0 - chord_error_m / r[i]);
    const int steps = std::max(1, static_cast<int>(std::ceil(phi / max_step)));
    for (int k = 0; k <= steps; ++k) {
      const double th = phi * k / steps;
      push(centre + r[i] * (std::cos(th) * u + std::sin(th) * w));
    }
  }
  push(c.vertices.back());
  return out;
}

double DevelopedLength(const BentPolyline& line) {
  const BentPolyline c = Cleaned(line);
  const std::vector<double> r = EffectiveRadii(c, nullptr);
  double length = 0.0;
  for (std::size_t i = 0; i + 1 < c.vertices.size(); ++i) {
    length += (c.vertices[i + 1] - c.vertices[i]).norm();
  }
  for (std::size_t i = 1; i + 1 < c.vertices.size(); ++i) {
    if (r[i] <= 0.0) continue;
    const double phi = TurnAngleOf(c.vertices, i);
    length += r[i] * phi - 2.0 * r[i] * std::tan(phi / 2);
  }
  return length;
}

bool BendRadiusFits(const BentPolyline& line) {
  bool fits = true;
  EffectiveRadii(Cleaned(line), &fits);
  return fits;
}

Eigen::Vector3d SampledCurve::PointAt(double s_m) const {
  if (points.empty()) return Eigen::Vector3d::Zero();
  if (s_m <= 0.0) return points.front();
  if (s_m >= s.back()) return points.back();
  const auto it = std::upper_bound(s.begin(), s.end(), s_m);
  const std::size_t j = static_cast<std::size_t>(it - s.begin());
  const double f = (s_m - s[j - 1]) / (s[j] - s[j - 1]);
  return (1.0 - f) * points[j - 1] + f * points[j];
}

Eigen::Vector3d SampledCurve::TangentAt(double s_m) const {
  if (points.size() < 2) return Eigen::Vector3d::UnitX();
  const double sc = std::clamp(s_m, 0.0, s.back());
  auto it = std::upper_bound(s.begin(), s.end(), sc);
  std::size_t j = static_cast<std::size_t>(it - s.begin());
  j = std::clamp<std::size_t>(j, 1, points.size() - 1);
  return (points[j] - points[j - 1]).normalized();
}

}  // namespace rebarcell::geometry
