// The region of the grid that holds an edge's first endpoint, as one key that orders a batch by
// world, then by region (x fastest): the key both of the checker's region orders sort by
// (planners/edge_region_order.h, planners/edge_chunk_order.h). Internal to planners/.
#pragma once

#include <cstdint>

#include "kernels/core/host_device.h"
#include "kernels/core/vec3.h"
#include "kernels/esdf/grid.h"
#include "planners/edge_check.h"

namespace aerobatch::detail {

struct EdgeRegionKey {
  Vec3 origin_m;
  float inv_resolution = 0.0f;
  GridShape shape;
  int32_t side_xy = 1, side_z = 1;  // a region's voxels along x and y, and along z
  int32_t rx = 1, ry = 1, rz = 1;   // regions along each axis of one world
  int64_t n_envs = 0, regions = 0;  // regions of the whole batch; key `regions` holds the bad envs

  // the voxel nearest p along one axis, clamped to the grid (NaN: the first), then its region
  AB_HD_INLINE int32_t region(float p, float origin, int32_t n, int32_t side) const {
    float f = (p - origin) * inv_resolution + 0.5f;
    if (!(f >= 0.0f)) f = 0.0f;
    const float top = float(n - 1);
    if (f > top) f = top;
    return int32_t(f) / side;
  }
  // edge i's key, in [0, regions]; an env out of range: regions (after every region)
  AB_HD_INLINE int64_t operator()(const EdgeBatchView& e, int64_t i) const {
    const int32_t env = e.env[i];
    if (env < 0 || int64_t(env) >= n_envs) return regions;
    const Vec3 a = e.a[i];
    const int64_t z = region(a.z, origin_m.z, shape.nz, side_z),
                  y = region(a.y, origin_m.y, shape.ny, side_xy);
    return ((int64_t(env) * rz + z) * ry + y) * rx + region(a.x, origin_m.x, shape.nx, side_xy);
  }
};

// The key of the worlds' regions of side_xy voxels along x and y and side_z along z (both >= 1)
inline EdgeRegionKey edge_region_key(const EsdfBatchView& worlds, int32_t side_xy, int32_t side_z) {
  EdgeRegionKey k;
  k.origin_m = worlds.origin_m;
  k.inv_resolution = 1.0f / worlds.resolution_m;
  k.shape = worlds.shape;
  k.side_xy = side_xy;
  k.side_z = side_z;
  k.rx = (worlds.shape.nx + side_xy - 1) / side_xy;
  k.ry = (worlds.shape.ny + side_xy - 1) / side_xy;
  k.rz = (worlds.shape.nz + side_z - 1) / side_z;
  k.n_envs = worlds.n_envs;
  k.regions = int64_t(k.rx) * k.ry * k.rz * worlds.n_envs;
  return k;
}

}  // namespace aerobatch::detail
