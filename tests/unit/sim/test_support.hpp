#pragma once
// Shared helpers for the plant-model tests: random states inside the joint ranges.
#include <random>

#include "exc/sim/arm_parameters.hpp"
#include "exc/sim/types.hpp"

namespace exc::sim::test {

inline Vec3 random_position(std::mt19937_64& rng, const ArmParameters& p) {
  Vec3 q;
  for (std::size_t i = 0; i < 3; ++i) {
    std::uniform_real_distribution<double> dist(p.link(i).min_position_rad,
                                                p.link(i).max_position_rad);
    q[static_cast<Eigen::Index>(i)] = dist(rng);
  }
  return q;
}

inline Vec3 random_velocity(std::mt19937_64& rng, double max_rad_s = 1.5) {
  std::uniform_real_distribution<double> dist(-max_rad_s, max_rad_s);
  return Vec3{dist(rng), dist(rng), dist(rng)};
}

inline double relative_error(double a, double b, double floor) {
  return std::abs(a - b) / std::max(std::abs(b), floor);
}

}  // namespace exc::sim::test
