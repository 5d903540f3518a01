// BVBS (.abs) writer. See bvbs.h and docs/formats/bvbs.md.
#include "core/formats/bvbs.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <numbers>
#include <stdexcept>
#include <unordered_set>
#include <vector>

#include <Eigen/Geometry>

namespace rebarcell::formats {
namespace {

// Vertices closer than this are one vertex; bends smaller than this are straight-through.
constexpr double kDuplicateM = 1e-9;
constexpr double kStraightRad = 1e-6;
// A bar is planar when every centreline vertex lies within 0.1 mm of the plane of its bends.
constexpr double kPlanarToleranceM = 1e-4;

// `value` with at most `decimals` decimals, trailing zeros (and a bare point) removed, "-0" -> "0".
std::string FormatTrimmed(double value, int decimals) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, value);
  std::string s = buf;
  if (s.find('.') != std::string::npos) {
    while (s.back() == '0') s.pop_back();
    if (s.back() == '.') s.pop_back();
  }
  if (s == "-0") s = "0";
  return s;
}

std::string FormatFixed3(double value) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.3f", value);
  return buf;
}

std::int64_t RoundMm(double metres) { return std::llround(metres * 1000.0); }

// Throws unless `text` is printable ASCII without '@'.
void CheckField(std::string_view text, std::string_view field, std::string_view where) {
  for (char ch : text) {
    const auto c = static_cast<unsigned char>(ch);
    if (c < 32 || c > 126 || ch == '@') {
      throw std::invalid_argument("BVBS: " + std::string(where) + ": field '" + std::string(field) +
                                  "' (\"" + std::string(text) +
                                  "\") must be printable ASCII without '@'");
    }
  }
}

struct Legs {
  bool planar = true;
  std::vector<std::int64_t> length_mm;    // outside leg lengths
  std::vector<double> angle_deg;          // signed bend after each leg (BF2D), last is 0
  std::vector<Eigen::Vector3d> vector_mm; // leg vectors (BF3D), Rebar frame
};

// Outside-dimension legs of a bar's centreline (notes §2.6): each straight part plus, at each
// bend end, (r + d/2) tan(phi/2) for bends up to 90 degrees and r + d/2 beyond (the leg is
// measured to the outside of the bend), r = centreline radius.
Legs ComputeLegs(const model::Rebar& bar) {
  const auto& in = bar.centerline_Rebar;
  if (in.bend_radius_m.size() != in.vertices.size()) {
    throw std::invalid_argument("BVBS: bar " + bar.label() +
                                ": centreline has a bend radius count different from its "
                                "vertex count");
  }
  std::vector<Eigen::Vector3d> v;
  std::vector<double> r;
  for (std::size_t i = 0; i < in.vertices.size(); ++i) {
    if (!in.vertices[i].allFinite() || !std::isfinite(in.bend_radius_m[i])) {
      throw std::invalid_argument("BVBS: bar " + bar.label() + ": centreline vertex " +
                                  std::to_string(i) + " is not finite");
    }
    if (!v.empty() && (in.vertices[i] - v.back()).norm() < kDuplicateM) continue;
    v.push_back(in.vertices[i]);
    r.push_back(std::max(0.0, in.bend_radius_m[i]));
  }
  // Drop straight-through inner vertices.
  for (std::size_t i = 1; i + 1 < v.size();) {
    const Eigen::Vector3d a = (v[i] - v[i - 1]).normalized();
    const Eigen::Vector3d b = (v[i + 1] - v[i]).normalized();
    if (std::acos(std::clamp(a.dot(b), -1.0, 1.0)) < kStraightRad) {
      v.erase(v.begin() + static_cast<std::ptrdiff_t>(i));
      r.erase(r.begin() + static_cast<std::ptrdiff_t>(i));
    } else {
      ++i;
    }
  }
  if (v.size() < 2) {
    throw std::invalid_argument("BVBS: bar " + bar.label() +
                                ": centreline has fewer than 2 distinct vertices");
  }
  const std::size_t n = v.size();
  const double half_d = bar.diameter_m / 2;
  std::vector<double> phi(n, 0.0), tangent(n, 0.0), outside(n, 0.0);
  std::vector<Eigen::Vector3d> u(n - 1);
  for (std::size_t k = 0; k + 1 < n; ++k) u[k] = (v[k + 1] - v[k]).normalized();
  for (std::size_t i = 1; i + 1 < n; ++i) {
    phi[i] = std::acos(std::clamp(u[i - 1].dot(u[i]), -1.0, 1.0));
    double radius = r[i];
    if (phi[i] > std::numbers::pi - kStraightRad) radius = 0.0;  // tan(phi/2) blows up
    tangent[i] = radius * std::tan(phi[i] / 2);
    outside[i] = phi[i] <= std::numbers::pi / 2 ? (radius + half_d) * std::tan(phi[i] / 2)
                                               : radius + half_d;
  }
  // Plane of the bends: the first non-degenerate bend's normal.
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();
  for (std::size_t i = 1; i + 1 < n; ++i) {
    const Eigen::Vector3d c = u[i - 1].cross(u[i]);
    if (c.norm() > 1e-9) {
      normal = c.normalized();
      break;
    }
  }
  Legs legs;
  if (normal.squaredNorm() > 0) {
    for (const auto& p : v) {
      if (std::abs((p - v[0]).dot(normal)) > kPlanarToleranceM) legs.planar = false;
    }
  } else if (n > 2) {
    // Only reversing (180 degree) bends: planar; any normal perpendicular to the legs does.
    normal = u[0].unitOrthogonal();
  }
  for (std::size_t k = 0; k + 1 < n; ++k) {
    const double straight = (v[k + 1] - v[k]).norm() - tangent[k] - tangent[k + 1];
    const double length = std::max(0.0, straight) + outside[k] + outside[k + 1];
    legs.length_mm.push_back(RoundMm(length));
    legs.vector_mm.push_back(u[k] * (length * 1000.0));
    double angle = 0.0;
    if (k + 2 < n) {
      angle = phi[k + 1] * 180.0 / std::numbers::pi;
      if (u[k].cross(u[k + 1]).dot(normal) < 0) angle = -angle;
    }
    legs.angle_deg.push_back(angle);
  }
  return legs;
}

std::string Record(const model::Rebar& bar, const BvbsOptions& options) {
  const std::string where = "bar " + bar.label();
  if (!(bar.diameter_m > 0) || !std::isfinite(bar.diameter_m)) {
    throw std::invalid_argument("BVBS: " + where + ": diameter must be positive");
  }
  const std::string mark = bar.mark.empty() ? std::to_string(bar.id.value()) : bar.mark;
  CheckField(mark, "p", where);
  CheckField(bar.grade, "g", where);
  const Legs legs = ComputeLegs(bar);
  std::int64_t total_mm = 0;
  for (auto l : legs.length_mm) total_mm += l;

  std::string s = legs.planar ? "BF2D" : "BF3D";
  s += "@Hj" + options.project + "@r" + options.plan + "@i" + options.index + "@p" + mark;
  s += "@l" + std::to_string(total_mm) + "@n1@e" + FormatFixed3(bar.mass_kg());
  s += "@d" + FormatTrimmed(bar.diameter_m * 1000.0, 1) + "@g" + bar.grade;
  s += "@s" + FormatTrimmed(model::MinMandrelDiameterM(bar.diameter_m) * 1000.0, 1) + "@v@G";
  for (std::size_t k = 0; k < legs.length_mm.size(); ++k) {
    if (legs.planar) {
      s += "l" + std::to_string(legs.length_mm[k]) + "@w" + FormatTrimmed(legs.angle_deg[k], 1) +
           "@";
    } else {
      const Eigen::Vector3d& w = legs.vector_mm[k];
      s += "x" + FormatTrimmed(std::round(w.x()), 0) + "@y" + FormatTrimmed(std::round(w.y()), 0) +
           "@z" + FormatTrimmed(std::round(w.z()), 0) + "@";
    }
  }
  s += "C";
  s += std::to_string(BvbsChecksum(s)) + "@\r\n";
  return s;
}

}  // namespace

int BvbsChecksum(std::string_view record_up_to_and_including_C) {
  std::uint64_t sum = 0;
  for (char ch : record_up_to_and_including_C) sum += static_cast<unsigned char>(ch);
  return 96 - static_cast<int>(sum % 32);
}

std::string WriteBvbs(const model::Cage& cage, const BvbsOptions& options) {
  CheckField(options.project, "j", "options");
  CheckField(options.plan, "r", "options");
  CheckField(options.index, "i", "options");
  std::vector<const model::Rebar*> order;
  if (cage.supplementary) {
    std::unordered_set<model::RebarId> seen;
    const auto& ids = cage.supplementary->installation_order;
    for (std::size_t k = 0; k < ids.size(); ++k) {
      const model::Rebar* bar = cage.FindBar(ids[k]);
      if (bar == nullptr) {
        throw std::invalid_argument("BVBS: installation_order[" + std::to_string(k) +
                                    "] names unknown bar #" + std::to_string(ids[k].value()));
      }
      if (!seen.insert(ids[k]).second) {
        throw std::invalid_argument("BVBS: installation_order[" + std::to_string(k) +
                                    "] repeats bar " + bar->label());
      }
      order.push_back(bar);
    }
    for (const auto& bar : cage.bars) {
      if (!seen.count(bar.id)) order.push_back(&bar);
    }
  } else {
    for (const auto& bar : cage.bars) order.push_back(&bar);
  }
  std::string out;
  for (const model::Rebar* bar : order) out += Record(*bar, options);
  return out;
}

}  // namespace rebarcell::formats
