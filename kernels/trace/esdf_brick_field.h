// An env's field for the exact march with its voxels in bricks: each 32-byte sector holds a 2 x 2 x
// 2 block of voxels and each 128-byte line a 4 x 4 x 2 block, so a cell's eight corners lie in 2.3
// lines on average (one when the cell straddles no face of a line: 9 cells in 32), where the
// float field's rows put them in four, one a row and plane. The same floats, blended the same
// way: every value is bit for bit EsdfEnvField's. Random edges of up to 2 m over dense forests
// touch 4.8 sectors and 3.1 lines an edge this way against 6.7 and 6.0 (a CPU count), and the
// edge checker, bound by L2, runs 1.13x (the march) to 1.16x (the cell slope) faster on an H100;
// the depth march, bound by issue, ran 1.39x slower for the index arithmetic, so it is not
// offered there (bench/RESULTS.md, session 30). The same memory as the field (x and y padded to 4
// voxels, z to 2); envs/esdf_bricks.h builds it.
//
// The layout is separable: voxel (x, y, z) lies at bx(x) + by(y) + bz(z), so a cell's corners are
// its base plus {0, dx} x {0, dy} x {0, dz}, as in EsdfEnvField, with steps that depend on the
// cell (dx 1, 7 or 23: within a sector, to the next sector, to the next line).
#pragma once

#include <cstdint>

#include "kernels/core/host_device.h"
#include "kernels/esdf/grid.h"
#include "kernels/trace/esdf_field.h"

namespace aerobatch {

// Where each voxel of a grid lies in its bricks
struct BrickLayout {
  uint32_t row = 0;    // floats a 4-voxel step along y: lines along x times 32
  uint32_t plane = 0;  // floats a 2-voxel step along z: row times lines along y
  int64_t floats = 0;  // an env's, padding included

  AB_HD_INLINE uint32_t bx(int32_t x) const {
    return (uint32_t(x) >> 2) * 32u + (uint32_t(x) & 2u) * 4u + (uint32_t(x) & 1u);
  }
  AB_HD_INLINE uint32_t by(int32_t y) const {
    return (uint32_t(y) >> 2) * row + (uint32_t(y) & 2u) * 8u + (uint32_t(y) & 1u) * 2u;
  }
  AB_HD_INLINE uint32_t bz(int32_t z) const {
    return (uint32_t(z) >> 1) * plane + (uint32_t(z) & 1u) * 4u;
  }
  AB_HD_INLINE uint32_t at(int32_t x, int32_t y, int32_t z) const { return bx(x) + by(y) + bz(z); }
};

// The layout of a grid: x and y padded to 4 voxels, z to 2
AB_HD_INLINE BrickLayout brick_layout(GridShape s) {
  BrickLayout l;
  const int64_t lines_x = (int64_t(s.nx) + 3) / 4, lines_y = (int64_t(s.ny) + 3) / 4,
                pairs_z = (int64_t(s.nz) + 1) / 2;
  l.row = uint32_t(lines_x * 32);
  l.plane = uint32_t(lines_x * 32 * lines_y);
  l.floats = lines_x * 32 * lines_y * pairs_z;
  return l;
}

// The bricks of a batch: env e's at bricks + e * layout.floats. bricks null: none.
struct EsdfBrickBatchView {
  const float* bricks = nullptr;
  BrickLayout layout;
};

// Load reads a float (the CUDA kernels' through the read-only cache); `locate` finds the cell as
// the float field does, whose floats are never read.
template <class Load = PlainLoad, class Form = AnyGrid>
struct EsdfBrickField {
  EsdfEnvField<Load, Form> locate;
  const float* bricks = nullptr;  // this env's
  BrickLayout layout;
  float resolution_m = 0.0f;  // the grid's (CellSlopeOf reads it)

  // c000 names the cell (the memo's key: one address a cell); dx, dy, dz its steps
  AB_HD_INLINE EsdfCell cell(Vec3 p) const {
    trilinear_detail::Axis ax, ay, az;
    locate.locate_axes(p, ax, ay, az);
    EsdfCell k;
    const uint32_t x0 = layout.bx(ax.i0), y0 = layout.by(ay.i0), z0 = layout.bz(az.i0);
    k.c000 = bricks + (x0 + y0 + z0);
    // an axis of one voxel reads i1 = i0: step 0
    k.dx = int64_t(layout.bx(ax.i1) - x0);
    k.dy = int64_t(layout.by(ay.i1) - y0);
    k.dz = int64_t(layout.bz(az.i1) - z0);
    k.wx = ax.w;
    k.wy = ay.w;
    k.wz = az.w;
    return k;
  }
  // corners in EsdfEnvField's order (its loads: base plus steps, whatever the steps are)
  AB_HD_INLINE void load_corners(const EsdfCell& k, float* c) const { locate.load_corners(k, c); }
  AB_HD_INLINE float operator()(Vec3 p) const {
    const EsdfCell k = cell(p);
    float c[8];
    load_corners(k, c);
    return blend_corners(c, k);
  }
};

// The brick field of env `env`, locating cells with that env's float field `locate`
template <class Load = PlainLoad, class Form = AnyGrid>
AB_HD_INLINE EsdfBrickField<Load, Form> esdf_brick_field(const EsdfEnvField<Load, Form>& locate,
                                                         const EsdfBrickBatchView& b, int64_t env) {
  EsdfBrickField<Load, Form> f;
  f.locate = locate;
  f.bricks = b.bricks + env * b.layout.floats;
  f.layout = b.layout;
  f.resolution_m = locate.resolution_m;
  return f;
}

}  // namespace aerobatch
