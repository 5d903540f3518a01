#include "core/sequencing/tie_points.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <map>
#include <stdexcept>

#include "core/geometry/polyline.h"

namespace rebarcell::sequencing {

namespace {

using Eigen::Vector3d;

constexpr double kCornerTurnRad = 30.0 * M_PI / 180.0;
constexpr double kCornerSlackM = 0.003;

bool IsBent(const model::Rebar& bar) { return bar.shape != model::ShapeKind::kStraight; }

// Corner vertices of a bar in the Cage frame with the distance within which a crossing counts
// as lying on that bend.
struct Corner {
  Vector3d p_Cage;
  double reach_m;
};

std::vector<Corner> Corners(const model::Rebar& bar) {
  std::vector<Corner> out;
  const geometry::BentPolyline& line = bar.centerline_Rebar;
  for (std::size_t i = 1; i + 1 < line.vertices.size(); ++i) {
    const double turn = geometry::TurnAngle(line, i);
    if (turn <= kCornerTurnRad) continue;
    const double r = i < line.bend_radius_m.size() ? line.bend_radius_m[i] : 0.0;
    out.push_back({bar.X_CageRebar * line.vertices[i], r * std::tan(0.5 * turn)});
  }
  return out;
}

}  // namespace

std::optional<TiePattern> ParseTiePattern(std::string_view text, std::string* error) {
  TiePattern p;
  if (text == "all") {
    p.kind = TiePatternKind::kAll;
    return p;
  }
  if (text == "perimeter-alternate" || text == "default") {
    p.kind = TiePatternKind::kPerimeterAlternate;
    return p;
  }
  constexpr std::string_view kEvery = "every-";
  if (text.substr(0, kEvery.size()) == kEvery) {
    const std::string_view num = text.substr(kEvery.size());
    int n = 0;
    const auto [ptr, ec] = std::from_chars(num.data(), num.data() + num.size(), n);
    if (ec == std::errc() && ptr == num.data() + num.size() && n >= 1) {
      p.kind = TiePatternKind::kEveryNth;
      p.n = n;
      return p;
    }
  }
  if (error != nullptr) {
    *error = "tie pattern '" + std::string(text) +
             "' is not one of: all, perimeter-alternate, every-N (N >= 1)";
  }
  return std::nullopt;
}

std::string ToString(const TiePattern& pattern) {
  switch (pattern.kind) {
    case TiePatternKind::kAll:
      return "all";
    case TiePatternKind::kPerimeterAlternate:
      return "perimeter-alternate";
    case TiePatternKind::kEveryNth:
      return "every-" + std::to_string(pattern.n);
  }
  return "?";
}

bool IsPerpendicularCrossing(const model::Crossing& c) {
  return std::abs(c.dir_a_Cage.dot(c.dir_b_Cage)) < 0.5;
}

std::vector<bool> SelectTieCrossings(const model::Cage& cage,
                                     const std::vector<model::Crossing>& crossings,
                                     const TiePattern& pattern) {
  const std::size_t n = crossings.size();
  std::vector<bool> tied(n, false);
  if (pattern.kind == TiePatternKind::kAll) {
    tied.assign(n, true);
    return tied;
  }
  if (pattern.kind == TiePatternKind::kEveryNth) {
    const std::size_t step = static_cast<std::size_t>(std::max(1, pattern.n));
    for (std::size_t k = 0; k < n; k += step) tied[k] = true;
    return tied;
  }
  std::map<std::int64_t, const model::Rebar*> bars;
  for (const model::Rebar& b : cage.bars) bars[b.id.value()] = &b;
  auto bar = [&](model::RebarId id) -> const model::Rebar& { return *bars.at(id.value()); };

  // Ranks of each crossing on its two bars, among crossings of the same kind (mat: with a
  // perpendicular straight bar; bent: between a bent and a straight bar, or two bent bars).
  enum Kind { kMat, kBentStraight, kOther };
  std::vector<Kind> kind(n, kOther);
  std::map<std::pair<std::int64_t, int>, std::vector<std::pair<double, std::size_t>>> lists;
  for (std::size_t k = 0; k < n; ++k) {
    const model::Crossing& c = crossings[k];
    if (!IsPerpendicularCrossing(c)) continue;
    const bool bent_a = IsBent(bar(c.bar_a)), bent_b = IsBent(bar(c.bar_b));
    kind[k] = !bent_a && !bent_b ? kMat : kBentStraight;
    lists[{c.bar_a.value(), kind[k]}].push_back({c.s_a_m, k});
    lists[{c.bar_b.value(), kind[k]}].push_back({c.s_b_m, k});
  }
  std::vector<int> rank_a(n, 0), rank_b(n, 0), count_a(n, 0), count_b(n, 0);
  for (auto& [key, list] : lists) {
    std::sort(list.begin(), list.end());
    for (std::size_t r = 0; r < list.size(); ++r) {
      const std::size_t k = list[r].second;
      if (crossings[k].bar_a.value() == key.first) {
        rank_a[k] = static_cast<int>(r);
        count_a[k] = static_cast<int>(list.size());
      } else {
        rank_b[k] = static_cast<int>(r);
        count_b[k] = static_cast<int>(list.size());
      }
    }
  }
  std::map<std::int64_t, std::vector<Corner>> corners;
  for (const model::Rebar& b : cage.bars) {
    if (IsBent(b)) corners[b.id.value()] = Corners(b);
  }
  for (std::size_t k = 0; k < n; ++k) {
    const model::Crossing& c = crossings[k];
    if (kind[k] == kOther) continue;
    const bool parity = (rank_a[k] + rank_b[k]) % 2 == 0;
    if (kind[k] == kMat) {
      const bool perimeter = rank_a[k] == 0 || rank_a[k] == count_a[k] - 1 || rank_b[k] == 0 ||
                             rank_b[k] == count_b[k] - 1;
      tied[k] = perimeter || parity;
      continue;
    }
    const double slack = bar(c.bar_a).diameter_m + bar(c.bar_b).diameter_m + kCornerSlackM;
    bool corner = false;
    for (model::RebarId id : {c.bar_a, c.bar_b}) {
      auto it = corners.find(id.value());
      if (it == corners.end()) continue;
      for (const Corner& co : it->second) {
        if ((c.p_Cage - co.p_Cage).norm() <= co.reach_m + slack) corner = true;
      }
    }
    tied[k] = corner || parity;
  }
  return tied;
}

std::vector<Vector3d> ApproachCandidates(const model::Crossing& c) {
  std::vector<Vector3d> out;
  const Vector3d nrm = c.dir_a_Cage.cross(c.dir_b_Cage);
  if (IsPerpendicularCrossing(c) && nrm.norm() > 1e-6) {
    const Vector3d u = nrm.normalized();
    out.push_back(u);
    out.push_back(-u);
    return out;
  }
  const Vector3d t = c.dir_a_Cage.normalized();
  Vector3d z = Vector3d::UnitZ() - Vector3d::UnitZ().dot(t) * t;
  if (z.norm() < 1e-6) z = Vector3d::UnitY() - Vector3d::UnitY().dot(t) * t;
  z.normalize();
  const Vector3d h = t.cross(z).normalized();
  out = {-z, z, h, -h};
  return out;
}

geometry::RigidTransform TieFrame(const model::Crossing& c, model::RebarId earlier,
                                  const Vector3d& approach_Cage) {
  Vector3d x;
  if (earlier == c.bar_a) {
    x = c.dir_a_Cage;
  } else if (earlier == c.bar_b) {
    x = c.dir_b_Cage;
  } else {
    throw std::logic_error("TieFrame: bar #" + std::to_string(earlier.value()) +
                           " is not one of the crossing's bars");
  }
  x.normalize();
  Vector3d z = approach_Cage - approach_Cage.dot(x) * x;
  if (z.norm() < 1e-6) throw std::logic_error("TieFrame: approach parallel to the bar");
  z.normalize();
  Eigen::Matrix3d R;
  R.col(0) = x;
  R.col(1) = z.cross(x);
  R.col(2) = z;
  return geometry::RigidTransform(R, c.p_Cage);
}

}  // namespace rebarcell::sequencing
