// DefaultCagePlacement (declared in cell_model.h): ARCHITECTURE.md §3.
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <vector>

#include "core/kinematics/cell_model.h"

namespace rebarcell::kinematics {
namespace {

struct Pt {
  Eigen::Vector2d xy;
  double r;
};

double Cross(const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
}

// Convex hull (Andrew's monotone chain), counter-clockwise.
std::vector<Eigen::Vector2d> Hull(std::vector<Eigen::Vector2d> p) {
  std::sort(p.begin(), p.end(), [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  });
  p.erase(std::unique(p.begin(), p.end()), p.end());
  if (p.size() < 3) return p;
  std::vector<Eigen::Vector2d> h(2 * p.size());
  std::size_t k = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    while (k >= 2 && Cross(h[k - 2], h[k - 1], p[i]) <= 0) --k;
    h[k++] = p[i];
  }
  for (std::size_t i = p.size() - 1, t = k + 1; i > 0; --i) {
    while (k >= t && Cross(h[k - 2], h[k - 1], p[i - 1]) <= 0) --k;
    h[k++] = p[i - 1];
  }
  h.resize(k - 1);
  return h;
}

struct Extent {
  double min_x, max_x, min_y, max_y;
  double w() const { return max_x - min_x; }
  double h() const { return max_y - min_y; }
};

Extent ExtentAt(const std::vector<Pt>& pts, double yaw) {
  const double c = std::cos(yaw), s = std::sin(yaw);
  Extent e{std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity(),
           std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()};
  for (const Pt& p : pts) {
    const double x = c * p.xy.x() - s * p.xy.y();
    const double y = s * p.xy.x() + c * p.xy.y();
    e.min_x = std::min(e.min_x, x - p.r);
    e.max_x = std::max(e.max_x, x + p.r);
    e.min_y = std::min(e.min_y, y - p.r);
    e.max_y = std::max(e.max_y, y + p.r);
  }
  return e;
}

// Wraps a yaw to (-pi/2, pi/2]: a rectangle's long side along x either way.
double WrapHalf(double a) {
  const double pi = std::numbers::pi;
  while (a > pi / 2) a -= pi;
  while (a <= -pi / 2) a += pi;
  return a;
}

}  // namespace

geometry::RigidTransform DefaultCagePlacement(const CellModel& cell, const model::Cage& cage) {
  std::vector<Pt> pts;
  double min_z = std::numeric_limits<double>::infinity();
  for (const model::Rebar& bar : cage.bars) {
    const double r = 0.5 * bar.diameter_m;
    for (const Eigen::Vector3d& p : bar.SampledCenterline_Cage().points) {
      pts.push_back({p.head<2>(), r});
      min_z = std::min(min_z, p.z() - r);
    }
  }
  if (pts.empty()) {
    throw std::invalid_argument("DefaultCagePlacement: cage '" + cage.name + "' has no bar");
  }
  // Candidate yaws: 0 (the cage's own axes) and every hull edge direction (the minimum-area
  // enclosing rectangle has a side on a hull edge), each turned so that the long side is on x.
  std::vector<Eigen::Vector2d> xy;
  xy.reserve(pts.size());
  for (const Pt& p : pts) xy.push_back(p.xy);
  const std::vector<Eigen::Vector2d> hull = Hull(xy);
  std::vector<double> candidates = {0.0, std::numbers::pi / 2};
  for (std::size_t i = 0; i < hull.size(); ++i) {
    const Eigen::Vector2d e = hull[(i + 1) % hull.size()] - hull[i];
    if (e.norm() > 0) {
      const double a = -std::atan2(e.y(), e.x());
      candidates.push_back(WrapHalf(a));
      candidates.push_back(WrapHalf(a + std::numbers::pi / 2));
    }
  }
  double best_yaw = 0.0;
  double best_area = std::numeric_limits<double>::infinity();
  for (double yaw : candidates) {
    const Extent e = ExtentAt(pts, yaw);
    if (e.w() + 1e-9 < e.h()) continue;  // long side must run along x
    const double area = e.w() * e.h();
    const bool first = !std::isfinite(best_area);
    const double tol = first ? 0.0 : 1e-9 * std::max(1.0, best_area);
    if (first || area < best_area - tol ||
        (std::abs(area - best_area) <= tol && std::abs(yaw) < std::abs(best_yaw))) {
      best_area = area;
      best_yaw = yaw;
    }
  }
  const Extent e = ExtentAt(pts, best_yaw);
  const TableDescription& table = cell.description().table;
  // The bars rest on spacers; a cage with supports of its own that reach lower (a jig) rests on
  // them instead.
  double lift = table.spacer_height_m - min_z;
  for (const model::Support& s : cage.supports) {
    for (int corner = 0; corner < 8; ++corner) {
      const Eigen::Vector3d half(corner & 1 ? 0.5 : -0.5, corner & 2 ? 0.5 : -0.5, corner & 4 ? 0.5 : -0.5);
      const Eigen::Vector3d p_Cage = s.X_CageSupport * Eigen::Vector3d(half.cwiseProduct(s.size_m));
      lift = std::max(lift, -p_Cage.z());
    }
  }
  const Eigen::Vector3d t(table.top_center_m.x() - 0.5 * (e.min_x + e.max_x),
                          table.top_center_m.y() - 0.5 * (e.min_y + e.max_y),
                          table.top_center_m.z() + lift);
  return geometry::RigidTransform(geometry::RotZ(best_yaw), t);
}

}  // namespace rebarcell::kinematics
