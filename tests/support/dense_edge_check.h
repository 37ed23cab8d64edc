// Dense-sampling reference for edge checks: the trilinear interpolant of a float ESDF grid
// evaluated in double (its own code: no library header is used), sampled along a segment at a
// fixed spacing. Shares no code with planners/edge_trace.h or kernels/.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

namespace aerobatch::testing {

struct DenseGrid {
  const float* distance_m = nullptr;  // (nz, ny, nx)
  int nx = 0, ny = 0, nz = 0;
  double resolution_m = 0.0;
  std::array<double, 3> origin_m{0.0, 0.0, 0.0};
};

// The interpolant at p, with p clamped to the box of voxel centres (the project's convention).
double dense_distance(const DenseGrid& g, const std::array<double, 3>& p);

// The minimum of the interpolant over samples a + (b - a) * k / n, k = 0..n, with n the smallest
// count giving a spacing <= spacing_voxels * resolution (default 1/64 voxel).
double dense_min_along(const DenseGrid& g, const std::array<double, 3>& a,
                       const std::array<double, 3>& b, double spacing_voxels = 1.0 / 64.0);

// Path length in double.
double polyline_length(const std::vector<std::array<double, 3>>& points);

}  // namespace aerobatch::testing
