#include "core/sequencing/grip_points.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "core/geometry/polyline.h"
#include "core/geometry/segment_distance.h"

namespace rebarcell::sequencing {

namespace {

using Eigen::Vector3d;
using geometry::RigidTransform;

// A straight run of the sampled centreline: [s0, s1] along the bar.
struct Leg {
  double s0 = 0.0, s1 = 0.0;
  Vector3d dir_Cell = Vector3d::UnitX();
  double length() const { return s1 - s0; }
};

std::vector<Leg> StraightRuns(const geometry::SampledCurve& c_Cell, double min_leg_m) {
  std::vector<Leg> legs;
  std::size_t i = 0;
  const std::size_t n = c_Cell.points.size();
  while (i + 1 < n) {
    const Vector3d d = (c_Cell.points[i + 1] - c_Cell.points[i]).normalized();
    std::size_t j = i + 1;
    while (j + 1 < n && (c_Cell.points[j + 1] - c_Cell.points[j]).normalized().dot(d) > 1.0 - 1e-9) ++j;
    if (c_Cell.s[j] - c_Cell.s[i] >= min_leg_m) legs.push_back({c_Cell.s[i], c_Cell.s[j], d});
    i = j;
  }
  return legs;
}

RigidTransform FrameAt(const Vector3d& p, const Vector3d& x_dir, const Vector3d& z_dir) {
  const Vector3d x = x_dir.normalized();
  Vector3d z = z_dir - z_dir.dot(x) * x;
  if (z.norm() < 1e-9) {
    const Vector3d alt = std::abs(x.z()) < 0.9 ? Vector3d(-Vector3d::UnitZ()) : Vector3d(Vector3d::UnitY());
    z = alt - alt.dot(x) * x;
  }
  z.normalize();
  Eigen::Matrix3d R;
  R.col(0) = x;
  R.col(1) = z.cross(x);
  R.col(2) = z;
  return RigidTransform(R, p);
}

// Distance from the segment a-b to the bar's own centreline, ignoring the part within
// `skip_m` of arc length `s`.
double OwnDistance(const geometry::SampledCurve& c, double s, double skip_m, const Vector3d& a,
                   const Vector3d& b) {
  double best = 1e9;
  for (std::size_t i = 0; i + 1 < c.points.size(); ++i) {
    if (std::abs(0.5 * (c.s[i] + c.s[i + 1]) - s) < skip_m) continue;
    best = std::min(best, geometry::SegmentSegmentDistance(a, b, c.points[i], c.points[i + 1]));
  }
  return best;
}

// The arc length nearest `s_target` within [lo, hi] that is at least `clearance` from every
// crossing, searching outwards in steps; nullopt when there is none within max_shift.
std::optional<double> ClearOf(double s_target, double lo, double hi,
                              const std::vector<double>& crossing_s, const GripOptions& o) {
  auto clear = [&](double s) {
    if (s < lo - 1e-12 || s > hi + 1e-12) return false;
    for (double c : crossing_s) {
      if (std::abs(c - s) < o.clearance_m) return false;
    }
    return true;
  };
  const int steps = static_cast<int>(std::floor(o.max_shift_m / o.shift_step_m));
  for (int k = 0; k <= steps; ++k) {
    for (int sign : {1, -1}) {
      const double s = s_target + sign * k * o.shift_step_m;
      if (clear(s)) return s;
      if (k == 0) break;
    }
  }
  return std::nullopt;
}

}  // namespace

GripChoice ChooseGrips(const model::Rebar& bar, const std::vector<double>& crossing_s_m,
                       const RigidTransform& X_CellCage, const GripOptions& o) {
  GripChoice out;
  const RigidTransform X_CellRebar = X_CellCage * bar.X_CageRebar;
  geometry::SampledCurve c = bar.SampledCenterline_Rebar();
  for (Vector3d& p : c.points) p = X_CellRebar * p;
  const double L = c.length();
  Vector3d centroid = Vector3d::Zero();
  for (const Vector3d& p : c.points) centroid += p;
  centroid /= static_cast<double>(std::max<std::size_t>(1, c.points.size()));

  struct Target {
    double s;
    double lo, hi;
    bool leg;  // on a straight leg (approach chosen among down / inward)
  };
  std::vector<Target> targets;
  const double end_margin = 0.5 * o.clearance_m;
  if (bar.shape == model::ShapeKind::kStraight) {
    targets.push_back({o.first_fraction * L, end_margin, L - end_margin, true});
    targets.push_back({o.second_fraction * L, end_margin, L - end_margin, true});
  } else {
    std::vector<Leg> legs = StraightRuns(c, o.min_leg_m);
    // Approach of a point: down where the bar is not vertical, else horizontal towards the
    // centroid; blocked when the bar's own other parts lie on the tool's way.
    auto blocked = [&](double s) {
      const Vector3d p = c.PointAt(s), t = c.TangentAt(s);
      Vector3d z = std::abs(t.z()) < 0.95 ? Vector3d(-Vector3d::UnitZ()) : Vector3d(centroid - p);
      z.z() = std::abs(t.z()) < 0.95 ? z.z() : 0.0;
      z -= z.dot(t) * t;
      if (z.norm() < 1e-9) return false;
      z.normalize();
      return OwnDistance(c, s, 0.1, p - 0.03 * z, p - o.approach_check_m * z) < 0.04;
    };
    if (legs.size() >= 2) {
      // Longest legs first (1 cm classes), unblocked before blocked, then the second leg as far
      // from the first as possible.
      auto key = [&](const Leg& l) {
        return std::make_pair(!blocked(0.5 * (l.s0 + l.s1)), std::lround(l.length() * 100.0));
      };
      std::vector<std::size_t> idx(legs.size());
      for (std::size_t i = 0; i < idx.size(); ++i) idx[i] = i;
      std::stable_sort(idx.begin(), idx.end(),
                       [&](std::size_t a, std::size_t b) { return key(legs[a]) > key(legs[b]); });
      const Leg& first = legs[idx[0]];
      const Vector3d m1 = c.PointAt(0.5 * (first.s0 + first.s1));
      std::size_t second = idx[1];
      for (std::size_t k = 1; k < idx.size(); ++k) {
        const Leg& l = legs[idx[k]];
        const Leg& best = legs[second];
        if (key(l) != key(best)) break;
        if ((c.PointAt(0.5 * (l.s0 + l.s1)) - m1).norm() >
            (c.PointAt(0.5 * (best.s0 + best.s1)) - m1).norm() + 1e-9) {
          second = idx[k];
        }
      }
      for (std::size_t li : {idx[0], second}) {
        const Leg& l = legs[li];
        targets.push_back({0.5 * (l.s0 + l.s1), l.s0 + end_margin, l.s1 - end_margin, true});
      }
    } else if (legs.size() == 1) {
      const Leg& l = legs[0];
      targets.push_back({l.s0 + 0.22 * l.length(), l.s0 + end_margin, l.s1 - end_margin, true});
      targets.push_back({l.s0 + 0.78 * l.length(), l.s0 + end_margin, l.s1 - end_margin, true});
    } else {
      // No straight leg (hoop, ring): either side of the highest point, loop_grip_fraction L away.
      std::size_t top = 0;
      for (std::size_t i = 1; i < c.points.size(); ++i) {
        if (c.points[i].z() > c.points[top].z() + 1e-9) top = i;
      }
      const double s_top = c.s[top];
      for (double ds : {-o.loop_grip_fraction * L, o.loop_grip_fraction * L}) {
        double s = s_top + ds;
        if (s < 0) s += L;
        if (s > L) s -= L;
        targets.push_back({s, std::max(0.0, s - o.max_shift_m), std::min(L, s + o.max_shift_m), false});
      }
    }
  }

  struct Placed {
    RigidTransform X_CellGrip;
  };
  std::vector<Placed> placed;
  for (const Target& t : targets) {
    double s = std::clamp(t.s, t.lo, std::max(t.lo, t.hi));
    if (auto cleared = ClearOf(s, t.lo, t.hi, crossing_s_m, o)) {
      s = *cleared;
    } else {
      std::ostringstream m;
      m << "grip at s = " << s << " m of " << bar.label() << " stays within " << o.clearance_m
        << " m of a crossing (no clear place within " << o.max_shift_m << " m)";
      out.notes.push_back(m.str());
    }
    const Vector3d p = c.PointAt(s);
    const Vector3d tan = c.TangentAt(s);
    Vector3d z;
    if (t.leg && std::abs(tan.z()) < 0.95) {
      z = -Vector3d::UnitZ();
    } else {
      z = centroid - p;
      if (t.leg) z.z() = 0.0;
    }
    z -= z.dot(tan) * tan;
    if (z.norm() < 1e-9) z = -Vector3d::UnitZ() - (-Vector3d::UnitZ()).dot(tan) * tan;
    placed.push_back({FrameAt(p, tan, z)});
  }
  if (placed.size() == 2) {
    const Vector3d a = placed[0].X_CellGrip.translation(), b = placed[1].X_CellGrip.translation();
    const bool swap = b.x() < a.x() - o.same_x_m || (std::abs(b.x() - a.x()) <= o.same_x_m && b.y() < a.y());
    if (swap) std::swap(placed[0], placed[1]);
  }
  const RigidTransform X_RebarCell = X_CellRebar.inverse();
  for (std::size_t k = 0; k < placed.size(); ++k) {
    model::GripPoint g;
    g.bar = bar.id;
    g.robot = k == 0 ? 0 : 2;
    g.X_RebarGrip = X_RebarCell * placed[k].X_CellGrip;
    out.grips.push_back(g);
  }
  return out;
}

}  // namespace rebarcell::sequencing
