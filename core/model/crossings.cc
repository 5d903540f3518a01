#include "core/model/crossings.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <stdexcept>
#include <string>
#include <tuple>

#include "core/geometry/segment_distance.h"

namespace rebarcell::model {
namespace {

// One bar's centreline in the Cage frame.
struct BarCurve {
  RebarId id;
  double diameter_m = 0.0;
  geometry::SampledCurve curve;
};

// A pair of segments (segment i of bar A, segment j of bar B) closer than the threshold.
struct NearPair {
  int i = 0;
  int j = 0;
  geometry::SegmentClosestPoints cp;
};

std::vector<BarCurve> CurvesOf(const Cage& cage, const CrossingOptions& options) {
  if (!(options.gap_tolerance_m >= 0.0) || !std::isfinite(options.gap_tolerance_m)) {
    throw std::invalid_argument("CrossingOptions.gap_tolerance_m must be finite and >= 0, got " +
                                std::to_string(options.gap_tolerance_m));
  }
  std::vector<BarCurve> out;
  out.reserve(cage.bars.size());
  for (const Rebar& bar : cage.bars) {
    out.push_back({bar.id, bar.diameter_m, bar.SampledCenterline_Cage()});
  }
  // Sorted by id so that (bar_a < bar_b) follows the index order.
  std::stable_sort(out.begin(), out.end(),
                   [](const BarCurve& x, const BarCurve& y) { return x.id < y.id; });
  return out;
}

double Threshold(const BarCurve& a, const BarCurve& b, const CrossingOptions& o) {
  return 0.5 * (a.diameter_m + b.diameter_m) + o.gap_tolerance_m;
}

int SegmentCount(const BarCurve& c) {
  return c.curve.points.size() < 2 ? 0 : static_cast<int>(c.curve.points.size()) - 1;
}

// Tests one segment pair and records it when near.
void TestPair(const BarCurve& a, int i, const BarCurve& b, int j, double threshold,
              std::vector<NearPair>* out) {
  const auto& pa = a.curve.points;
  const auto& pb = b.curve.points;
  const geometry::SegmentClosestPoints cp = geometry::ClosestPointsSegmentSegment(
      pa[static_cast<std::size_t>(i)], pa[static_cast<std::size_t>(i) + 1],
      pb[static_cast<std::size_t>(j)], pb[static_cast<std::size_t>(j) + 1]);
  if (cp.distance <= threshold) out->push_back({i, j, cp});
}

// Disjoint-set forest over region indices.
struct UnionFind {
  std::vector<int> parent;
  explicit UnionFind(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }
  int Find(int x) {
    while (parent[static_cast<std::size_t>(x)] != x) {
      parent[static_cast<std::size_t>(x)] =
          parent[static_cast<std::size_t>(parent[static_cast<std::size_t>(x)])];
      x = parent[static_cast<std::size_t>(x)];
    }
    return x;
  }
  void Unite(int x, int y) {
    x = Find(x);
    y = Find(y);
    if (x == y) return;
    if (y < x) std::swap(x, y);
    parent[static_cast<std::size_t>(y)] = x;
  }
};

// Better representative of a contact region: the smaller distance, then the smaller (i, j).
bool Better(const NearPair& x, const NearPair& y) {
  if (x.cp.distance != y.cp.distance) return x.cp.distance < y.cp.distance;
  return std::tie(x.i, x.j) < std::tie(y.i, y.j);
}

// Groups the near segment pairs of one bar pair into contact regions and appends one crossing
// per region. Two pairs are in one region when their segments are neighbours on both bars
// (|di| <= 1 and |dj| <= 1); regions whose closest points are within a bar diameter of each
// other are merged as well (the seam of a closed hoop, both hooks of a link at one corner).
void AppendCrossings(const BarCurve& a, const BarCurve& b, const CrossingOptions& options,
                     std::vector<NearPair> near, std::vector<Crossing>* out) {
  if (near.empty()) return;
  std::sort(near.begin(), near.end(),
            [](const NearPair& x, const NearPair& y) { return std::tie(x.i, x.j) < std::tie(y.i, y.j); });
  const std::size_t n = near.size();
  UnionFind uf(n);
  for (std::size_t k = 0; k < n; ++k) {
    for (int di = 0; di <= 1; ++di) {
      const int ti = near[k].i + di;
      const int tj_lo = near[k].j - 1;
      auto it = std::lower_bound(near.begin(), near.end(), std::make_pair(ti, tj_lo),
                                 [](const NearPair& x, const std::pair<int, int>& key) {
                                   return std::tie(x.i, x.j) < std::tie(key.first, key.second);
                                 });
      for (; it != near.end() && it->i == ti && it->j <= near[k].j + 1; ++it) {
        const std::size_t m = static_cast<std::size_t>(it - near.begin());
        if (m != k) uf.Unite(static_cast<int>(k), static_cast<int>(m));
      }
    }
  }
  // Representative per region.
  std::vector<int> rep(n, -1);
  for (std::size_t k = 0; k < n; ++k) {
    const int root = uf.Find(static_cast<int>(k));
    int& r = rep[static_cast<std::size_t>(root)];
    if (r < 0 || Better(near[k], near[static_cast<std::size_t>(r)])) r = static_cast<int>(k);
  }
  std::vector<int> roots;
  for (std::size_t k = 0; k < n; ++k) {
    if (uf.Find(static_cast<int>(k)) == static_cast<int>(k)) roots.push_back(static_cast<int>(k));
  }
  // Spatial merge of regions.
  const double merge_m =
      Threshold(a, b, options) + std::max(a.diameter_m, b.diameter_m);
  for (std::size_t x = 0; x < roots.size(); ++x) {
    for (std::size_t y = x + 1; y < roots.size(); ++y) {
      const NearPair& px = near[static_cast<std::size_t>(rep[static_cast<std::size_t>(roots[x])])];
      const NearPair& py = near[static_cast<std::size_t>(rep[static_cast<std::size_t>(roots[y])])];
      const Eigen::Vector3d mx = 0.5 * (px.cp.p + px.cp.q);
      const Eigen::Vector3d my = 0.5 * (py.cp.p + py.cp.q);
      if ((mx - my).norm() <= merge_m) uf.Unite(roots[x], roots[y]);
    }
  }
  std::vector<int> best(n, -1);
  for (std::size_t k = 0; k < n; ++k) {
    const int root = uf.Find(static_cast<int>(k));
    int& r = best[static_cast<std::size_t>(root)];
    if (r < 0 || Better(near[k], near[static_cast<std::size_t>(r)])) r = static_cast<int>(k);
  }
  const std::size_t first = out->size();
  for (std::size_t k = 0; k < n; ++k) {
    if (uf.Find(static_cast<int>(k)) != static_cast<int>(k)) continue;
    const NearPair& np = near[static_cast<std::size_t>(best[k])];
    const auto i = static_cast<std::size_t>(np.i);
    const auto j = static_cast<std::size_t>(np.j);
    const auto& pa = a.curve.points;
    const auto& pb = b.curve.points;
    Crossing c;
    c.bar_a = a.id;
    c.bar_b = b.id;
    c.p_Cage = 0.5 * (np.cp.p + np.cp.q);
    c.dir_a_Cage = (pa[i + 1] - pa[i]).normalized();
    c.dir_b_Cage = (pb[j + 1] - pb[j]).normalized();
    c.s_a_m = a.curve.s[i] + np.cp.s * (a.curve.s[i + 1] - a.curve.s[i]);
    c.s_b_m = b.curve.s[j] + np.cp.t * (b.curve.s[j + 1] - b.curve.s[j]);
    c.distance_m = np.cp.distance;
    c.clearance_m = np.cp.distance - 0.5 * (a.diameter_m + b.diameter_m);
    out->push_back(c);
  }
  std::sort(out->begin() + static_cast<std::ptrdiff_t>(first), out->end(),
            [](const Crossing& x, const Crossing& y) {
              if (x.s_a_m != y.s_a_m) return x.s_a_m < y.s_a_m;
              return x.s_b_m < y.s_b_m;
            });
}

}  // namespace

std::vector<Crossing> FindCrossings(const Cage& cage, const CrossingOptions& options) {
  const std::vector<BarCurve> bars = CurvesOf(cage, options);
  std::vector<Crossing> out;
  if (bars.size() < 2) return out;

  // Uniform grid over segment boxes inflated by half the largest threshold: two segments closer
  // than the threshold share at least the cell that holds the midpoint of their closest points.
  double max_d = 0.0;
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300);
  Eigen::Vector3d hi = Eigen::Vector3d::Constant(-1e300);
  for (const auto& b : bars) {
    max_d = std::max(max_d, b.diameter_m);
    for (const auto& p : b.curve.points) {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
  }
  const double reach = max_d + options.gap_tolerance_m;  // largest threshold
  const double half = 0.5 * reach;
  const double h = std::max(2.0 * reach, 0.02);
  lo.array() -= reach;
  hi.array() += reach;
  const Eigen::Vector3d extent = hi - lo;
  constexpr std::int64_t kMaxCells = (std::int64_t{1} << 20) - 1;
  for (int k = 0; k < 3; ++k) {
    if (!std::isfinite(extent[k]) || extent[k] / h > static_cast<double>(kMaxCells)) {
      throw std::invalid_argument("FindCrossings: cage extent is not finite or too large");
    }
  }
  auto cell = [&](double v, int axis) {
    return static_cast<std::int64_t>(std::floor((v - lo[axis]) / h));
  };

  // (cell key, global segment) entries.
  std::vector<int> seg_bar;
  std::vector<int> seg_index;
  std::vector<std::pair<std::uint64_t, int>> entries;
  for (std::size_t bi = 0; bi < bars.size(); ++bi) {
    const auto& pts = bars[bi].curve.points;
    for (int si = 0; si < SegmentCount(bars[bi]); ++si) {
      const int g = static_cast<int>(seg_bar.size());
      seg_bar.push_back(static_cast<int>(bi));
      seg_index.push_back(si);
      const Eigen::Vector3d& p0 = pts[static_cast<std::size_t>(si)];
      const Eigen::Vector3d& p1 = pts[static_cast<std::size_t>(si) + 1];
      // Long segments are cut into pieces of at most one cell so that their boxes stay tight.
      const int pieces = std::max(1, static_cast<int>(std::ceil((p1 - p0).norm() / h)));
      const std::size_t before = entries.size();
      for (int k = 0; k < pieces; ++k) {
        const Eigen::Vector3d a = p0 + (p1 - p0) * (static_cast<double>(k) / pieces);
        const Eigen::Vector3d b = p0 + (p1 - p0) * (static_cast<double>(k + 1) / pieces);
        const Eigen::Vector3d bl = a.cwiseMin(b).array() - half;
        const Eigen::Vector3d bh = a.cwiseMax(b).array() + half;
        for (std::int64_t x = cell(bl.x(), 0); x <= cell(bh.x(), 0); ++x) {
          for (std::int64_t y = cell(bl.y(), 1); y <= cell(bh.y(), 1); ++y) {
            for (std::int64_t z = cell(bl.z(), 2); z <= cell(bh.z(), 2); ++z) {
              const std::uint64_t key = (static_cast<std::uint64_t>(x) << 42) |
                                        (static_cast<std::uint64_t>(y) << 21) |
                                        static_cast<std::uint64_t>(z);
              entries.emplace_back(key, g);
            }
          }
        }
      }
      std::sort(entries.begin() + static_cast<std::ptrdiff_t>(before), entries.end());
      entries.erase(std::unique(entries.begin() + static_cast<std::ptrdiff_t>(before), entries.end()),
                    entries.end());
    }
  }
  std::sort(entries.begin(), entries.end());

  // Candidate segment pairs of different bars sharing a cell.
  std::vector<std::pair<int, int>> candidates;
  for (std::size_t k = 0; k < entries.size();) {
    std::size_t end = k;
    while (end < entries.size() && entries[end].first == entries[k].first) ++end;
    for (std::size_t x = k; x < end; ++x) {
      for (std::size_t y = x + 1; y < end; ++y) {
        const int gx = entries[x].second;
        const int gy = entries[y].second;
        if (seg_bar[static_cast<std::size_t>(gx)] == seg_bar[static_cast<std::size_t>(gy)]) continue;
        candidates.emplace_back(std::min(gx, gy), std::max(gx, gy));
      }
    }
    k = end;
  }
  std::sort(candidates.begin(), candidates.end());
  candidates.erase(std::unique(candidates.begin(), candidates.end()), candidates.end());

  // Exact test; candidates are sorted by (bar, segment) of the first then the second segment,
  // and segments are numbered bar by bar, so near pairs come grouped by bar pair after sorting.
  struct Hit {
    int bar_a, bar_b;
    NearPair np;
  };
  std::vector<Hit> hits;
  for (const auto& [gx, gy] : candidates) {
    const int ba = seg_bar[static_cast<std::size_t>(gx)];
    const int bb = seg_bar[static_cast<std::size_t>(gy)];
    const BarCurve& A = bars[static_cast<std::size_t>(ba)];
    const BarCurve& B = bars[static_cast<std::size_t>(bb)];
    std::vector<NearPair> one;
    TestPair(A, seg_index[static_cast<std::size_t>(gx)], B, seg_index[static_cast<std::size_t>(gy)],
             Threshold(A, B, options), &one);
    if (!one.empty()) hits.push_back({ba, bb, one.front()});
  }
  std::stable_sort(hits.begin(), hits.end(), [](const Hit& x, const Hit& y) {
    return std::tie(x.bar_a, x.bar_b) < std::tie(y.bar_a, y.bar_b);
  });
  for (std::size_t k = 0; k < hits.size();) {
    std::size_t end = k;
    std::vector<NearPair> group;
    while (end < hits.size() && hits[end].bar_a == hits[k].bar_a && hits[end].bar_b == hits[k].bar_b) {
      group.push_back(hits[end].np);
      ++end;
    }
    AppendCrossings(bars[static_cast<std::size_t>(hits[k].bar_a)],
                    bars[static_cast<std::size_t>(hits[k].bar_b)], options, std::move(group), &out);
    k = end;
  }
  return out;
}

std::vector<Crossing> FindCrossingsBruteForce(const Cage& cage, const CrossingOptions& options) {
  const std::vector<BarCurve> bars = CurvesOf(cage, options);
  std::vector<Crossing> out;
  for (std::size_t a = 0; a < bars.size(); ++a) {
    for (std::size_t b = a + 1; b < bars.size(); ++b) {
      const double threshold = Threshold(bars[a], bars[b], options);
      std::vector<NearPair> near;
      for (int i = 0; i < SegmentCount(bars[a]); ++i) {
        for (int j = 0; j < SegmentCount(bars[b]); ++j) {
          TestPair(bars[a], i, bars[b], j, threshold, &near);
        }
      }
      AppendCrossings(bars[a], bars[b], options, std::move(near), &out);
    }
  }
  return out;
}

}  // namespace rebarcell::model
