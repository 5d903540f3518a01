// RRT-Connect with our seeded sampler: finds a path around a wall and is deterministic across
// threads (OMPL's global random seed is never used).
#include "core/planning/rrt_connect.h"

#include <cstdint>
#include <thread>

#include <gtest/gtest.h>

namespace rebarcell::planning {
namespace {

// splitmix64 → [0, 1) from the top 53 bits; a test-local generator.
struct TestUniform {
  std::uint64_t state;
  double operator()() {
    std::uint64_t z = (state += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    z ^= z >> 31;
    return static_cast<double>(z >> 11) * 0x1.0p-53;
  }
};

// A 2-D square [0, 1]^2 with a wall at x in [0.45, 0.55] for y < 0.8.
bool Free(const Eigen::VectorXd& q) { return !(q[0] > 0.45 && q[0] < 0.55 && q[1] < 0.8); }
bool MotionFree(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  const int n = 1 + static_cast<int>((b - a).norm() / 0.002);
  for (int i = 0; i <= n; ++i) {
    if (!Free(a + (b - a) * (static_cast<double>(i) / n))) return false;
  }
  return true;
}

RrtResult Solve(std::uint64_t seed) {
  TestUniform u{seed};
  const Uniform01 uniform = [&u] { return u(); };
  RrtParams params;
  params.range = 0.1;
  RrtResult r = PlanRrtConnect(Eigen::Vector2d(0, 0), Eigen::Vector2d(1, 1),
                               Eigen::Vector2d(0.1, 0.1), Eigen::Vector2d(0.9, 0.1), Free,
                               MotionFree, uniform, params, {});
  if (r.solved) r.path = ShortcutPath(r.path, MotionFree, uniform, params.shortcut_attempts);
  return r;
}

TEST(RrtConnectTest, FindsAPathAroundAWall) {
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    const RrtResult r = Solve(seed);
    ASSERT_TRUE(r.solved) << "seed " << seed;
    EXPECT_EQ(r.path.front(), Eigen::Vector2d(0.1, 0.1));
    EXPECT_EQ(r.path.back(), Eigen::Vector2d(0.9, 0.1));
    bool went_over = false;
    for (std::size_t i = 0; i + 1 < r.path.size(); ++i) {
      EXPECT_TRUE(MotionFree(r.path[i], r.path[i + 1])) << "seed " << seed << " edge " << i;
      went_over = went_over || r.path[i][1] >= 0.8;
    }
    EXPECT_TRUE(went_over) << "seed " << seed;
  }
}

TEST(RrtConnectTest, SameSeedSamePathInOtherThreads) {
  const RrtResult ref = Solve(42);
  ASSERT_TRUE(ref.solved);
  RrtResult a, b;
  std::thread ta([&] { a = Solve(42); });
  std::thread tb([&] { b = Solve(42); });
  ta.join();
  tb.join();
  for (const RrtResult* r : {&a, &b}) {
    ASSERT_EQ(r->path.size(), ref.path.size());
    EXPECT_EQ(r->iterations, ref.iterations);
    for (std::size_t i = 0; i < ref.path.size(); ++i) {
      EXPECT_EQ(r->path[i], ref.path[i]) << "state " << i;  // bit-exact
    }
  }
  const RrtResult other = Solve(43);
  ASSERT_TRUE(other.solved);
  EXPECT_FALSE(other.path.size() == ref.path.size() && other.path[1] == ref.path[1]);
}

TEST(RrtConnectTest, ReportsFailureWhenBlocked) {
  TestUniform u{7};
  RrtParams params;
  params.max_iterations = 300;
  auto closed = [](const Eigen::VectorXd& q) { return !(q[0] > 0.45 && q[0] < 0.55); };
  auto closed_motion = [&](const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
    const int n = 1 + static_cast<int>((b - a).norm() / 0.002);
    for (int i = 0; i <= n; ++i) {
      if (!closed(a + (b - a) * (static_cast<double>(i) / n))) return false;
    }
    return true;
  };
  const RrtResult r = PlanRrtConnect(Eigen::Vector2d(0, 0), Eigen::Vector2d(1, 1),
                                     Eigen::Vector2d(0.1, 0.1), Eigen::Vector2d(0.9, 0.1), closed,
                                     closed_motion, [&u] { return u(); }, params, {});
  EXPECT_FALSE(r.solved);
  EXPECT_FALSE(r.cancelled);
  EXPECT_EQ(r.iterations, 300);
}

}  // namespace
}  // namespace rebarcell::planning
