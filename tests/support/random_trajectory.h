// A seeded random walk of waypoints and its minimum-snap trajectory, for the batched-dynamics
// tests: `points` waypoints (steps of 1 to 2 m forward, up to 1 m sideways and 0.3 m up or down)
// from (0, 0, 1.5), with yaw; the counter RNG keyed by (seed, purpose).
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "kernels/core/philox.h"
#include "kernels/core/sampling.h"
#include "planners/trajectory/min_snap.h"

namespace aerobatch::testing {

inline MinSnapTrajectory random_trajectory(uint64_t seed, int points, uint32_t purpose) {
  const RandomStream rng{seed, purpose};
  std::vector<std::array<double, 3>> wp{{0.0, 0.0, 1.5}};
  std::vector<double> yaw{0.0};
  for (int k = 1; k < points; ++k) {
    const Philox4x32Counter bits = rng.draw4(0, uint32_t(k));
    float u[4];
    for (int j = 0; j < 4; ++j) u[j] = uniform_float(bits.v[j]);
    const std::array<double, 3>& p = wp.back();
    wp.push_back({p[0] + 1.0 + u[0], p[1] + 2.0 * u[1] - 1.0, p[2] + 0.6 * u[2] - 0.3});
    yaw.push_back(yaw.back() + 1.5 * u[3] - 0.75);
  }
  return min_snap_through(wp, yaw, 1.0, 1.0);
}

}  // namespace aerobatch::testing
