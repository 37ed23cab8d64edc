#include "tests/support/dense_edge_check.h"

#include <algorithm>
#include <cmath>

namespace aerobatch::testing {

double dense_distance(const DenseGrid& g, const std::array<double, 3>& p) {
  const int n[3] = {g.nx, g.ny, g.nz};
  int i0[3];
  double w[3];
  for (int a = 0; a < 3; ++a) {
    double u = (p[size_t(a)] - g.origin_m[size_t(a)]) / g.resolution_m;
    u = std::min(std::max(u, 0.0), double(n[a] - 1));
    int i = int(std::floor(u));
    if (i > n[a] - 2) i = std::max(n[a] - 2, 0);
    i0[a] = i;
    w[a] = n[a] > 1 ? u - double(i) : 0.0;
  }
  auto at = [&](int dx, int dy, int dz) {
    const int x = std::min(i0[0] + dx, g.nx - 1), y = std::min(i0[1] + dy, g.ny - 1),
              z = std::min(i0[2] + dz, g.nz - 1);
    return double(g.distance_m[(size_t(z) * size_t(g.ny) + size_t(y)) * size_t(g.nx) + size_t(x)]);
  };
  double sum = 0.0;
  for (int dz = 0; dz < 2; ++dz)
    for (int dy = 0; dy < 2; ++dy)
      for (int dx = 0; dx < 2; ++dx) {
        const double wt =
            (dx ? w[0] : 1.0 - w[0]) * (dy ? w[1] : 1.0 - w[1]) * (dz ? w[2] : 1.0 - w[2]);
        sum += wt * at(dx, dy, dz);
      }
  return sum;
}

double dense_min_along(const DenseGrid& g, const std::array<double, 3>& a,
                       const std::array<double, 3>& b, double spacing_voxels) {
  const double dx = b[0] - a[0], dy = b[1] - a[1], dz = b[2] - a[2];
  const double len = std::sqrt(dx * dx + dy * dy + dz * dz);
  const double spacing = spacing_voxels * g.resolution_m;
  const int64_t n = std::max<int64_t>(1, int64_t(std::ceil(len / spacing)));
  double best = dense_distance(g, a);
  for (int64_t k = 1; k <= n; ++k) {
    const double t = double(k) / double(n);
    best = std::min(best, dense_distance(g, {a[0] + dx * t, a[1] + dy * t, a[2] + dz * t}));
  }
  return best;
}

double polyline_length(const std::vector<std::array<double, 3>>& pts) {
  double s = 0.0;
  for (size_t i = 1; i < pts.size(); ++i) {
    const double dx = pts[i][0] - pts[i - 1][0], dy = pts[i][1] - pts[i - 1][1],
                 dz = pts[i][2] - pts[i - 1][2];
    s += std::sqrt(dx * dx + dy * dy + dz * dz);
  }
  return s;
}

}  // namespace aerobatch::testing
