// Window geometry: a wall across x at the grid's middle voxel plane, with one square window whose
// centre is drawn per world.
#pragma once

#include <cmath>

#include "envs/families/world_spec.h"
#include "kernels/core/philox.h"
#include "kernels/core/sampling.h"

namespace aerobatch {

// The middle voxel centre along an axis of n voxels: the prototype's wall at x = 20 m for 80.
AB_HD_INLINE float grid_middle_m(float origin_m, int32_t n, float resolution_m) {
  return origin_m + float(n / 2) * resolution_m;
}

AB_HD_INLINE Vec3 window_centre(const WorldSpec& w, uint64_t world) {
  const RandomStream stream{w.seed, kPurposeWindow};
  const Philox4x32Counter r = stream.draw4(world, 0);
  const WindowParams& p = w.window;
  Vec3 c;
  c.x = grid_middle_m(w.origin_m.x, w.shape.nx, w.resolution_m);
  c.y = grid_middle_m(w.origin_m.y, w.shape.ny, w.resolution_m) +
        uniform_in(-p.jitter_y_m, p.jitter_y_m, r.v[0]);
  c.z = grid_middle_m(w.origin_m.z, w.shape.nz, w.resolution_m) +
        uniform_in(-p.jitter_z_m, p.jitter_z_m, r.v[1]);
  return c;
}

// The wall with its window centred at c (window_centre of the world).
AB_HD_INLINE bool window_occupied_at(const WorldSpec& w, Vec3 c, Vec3 p) {
  if (!(fabsf(p.x - c.x) < 0.5f * w.window.wall_thickness_m)) return false;
  const float h = w.window.window_half_m;
  return !(fabsf(p.y - c.y) < h && fabsf(p.z - c.z) < h);
}

AB_HD_INLINE bool window_occupied(const WorldSpec& w, uint64_t world, Vec3 p) {
  return window_occupied_at(w, window_centre(w, world), p);
}

}  // namespace aerobatch
