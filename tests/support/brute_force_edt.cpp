#include "tests/support/brute_force_edt.h"

#include <cmath>

namespace aerobatch::testing {

std::vector<int64_t> brute_force_other_class_sq(const std::vector<uint8_t>& occ, int nx, int ny,
                                                int nz) {
  struct P {
    int i, j, k;
  };
  std::vector<P> occupied, free_voxels;
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i)
        (occ[(size_t(k) * ny + j) * nx + i] ? occupied : free_voxels).push_back({i, j, k});
  std::vector<int64_t> out(occ.size(), -1);
#pragma omp parallel for schedule(dynamic, 64)
  for (int64_t v = 0; v < int64_t(occ.size()); ++v) {
    const int i = int(v % nx), j = int((v / nx) % ny), k = int(v / (int64_t(nx) * ny));
    const std::vector<P>& others = occ[size_t(v)] ? free_voxels : occupied;
    int64_t best = -1;
    for (const P& p : others) {
      const int64_t di = p.i - i, dj = p.j - j, dk = p.k - k;
      const int64_t d2 = di * di + dj * dj + dk * dk;
      if (best < 0 || d2 < best) best = d2;
    }
    out[size_t(v)] = best;
  }
  return out;
}

std::vector<double> brute_force_signed_m(const std::vector<uint8_t>& occ, int nx, int ny, int nz,
                                         double resolution_m, double cap_m) {
  const std::vector<int64_t> d2 = brute_force_other_class_sq(occ, nx, ny, nz);
  std::vector<double> out(d2.size());
  for (size_t v = 0; v < d2.size(); ++v) {
    const double sign = occ[v] ? -1.0 : 1.0;
    out[v] = d2[v] < 0 ? sign * cap_m : sign * (std::sqrt(double(d2[v])) - 0.5) * resolution_m;
  }
  return out;
}

}  // namespace aerobatch::testing
