// Brute-force signed distance reference: for every voxel, the nearest voxel of the other class by
// exhaustive search. Shares no code with the library's transform.
#pragma once

#include <cstdint>
#include <vector>

namespace aerobatch::testing {

// Squared centre-to-centre distance (voxels^2) from each voxel to the nearest voxel of the other
// class, or -1 where the grid has no voxel of the other class. occ: (nz, ny, nx), nonzero =
// occupied.
std::vector<int64_t> brute_force_other_class_sq(const std::vector<uint8_t>& occ, int nx, int ny,
                                                int nz);

// The signed field in metres computed in double from the brute-force distances:
// +-(sqrt(d2) - 0.5) * res, or +-cap_m where the other class is absent.
std::vector<double> brute_force_signed_m(const std::vector<uint8_t>& occ, int nx, int ny, int nz,
                                         double resolution_m, double cap_m);

}  // namespace aerobatch::testing
