#pragma once
// Seeded random numbers for property tests: std::mt19937_64 with uniforms made from raw bits,
// so the cases are the same with every standard library.

#include <cstdint>
#include <random>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace rebarcell::geometry::testing {

class TestRandom {
 public:
  explicit TestRandom(std::uint64_t seed) : engine_(seed) {}
  // Uniform in [0, 1) from the top 53 bits.
  double Uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
  Eigen::Vector3d Vector(double lo, double hi) {
    return {Uniform(lo, hi), Uniform(lo, hi), Uniform(lo, hi)};
  }
  // A unit quaternion, uniform over rotations (rejection from the 4-ball).
  Eigen::Quaterniond Rotation() {
    while (true) {
      const Eigen::Vector4d v(Uniform(-1, 1), Uniform(-1, 1), Uniform(-1, 1), Uniform(-1, 1));
      const double n = v.norm();
      if (n > 0.1 && n <= 1.0) return Eigen::Quaterniond(v[0] / n, v[1] / n, v[2] / n, v[3] / n);
    }
  }

 private:
  std::mt19937_64 engine_;
};

}  // namespace rebarcell::geometry::testing
