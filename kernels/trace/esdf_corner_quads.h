// An env's field for the exact march with its corners in quads: voxel (x, y, z) holds its own value
// and those of its +y, +z and +y+z neighbours (clamped to the grid), so a sample's eight corners
// are two 16-byte loads (the base voxel's quad and its +x neighbour's) instead of eight 4-byte ones
// from four rows. The same floats, blended the same way: every value is bit for bit EsdfEnvField's.
// bench/render_warp_requests.h counts what this asks of L1 against the float field (about 4x fewer
// 128-byte lines a W1 ray); it costs 4x the field's memory (envs/corner_quads.h builds it).
#pragma once

#include <cstdint>

#include "kernels/core/host_device.h"
#include "kernels/esdf/grid.h"
#include "kernels/trace/esdf_field.h"

namespace aerobatch {

struct alignas(16) CornerQuad {
  float c, cy, cz, cyz;  // the voxel's value, then its +y, +z and +y+z neighbours'
};

// The quads of a batch, laid out as its field: (n_envs, nz, ny, nx). quads null: none.
struct CornerQuadBatchView {
  const CornerQuad* quads = nullptr;
  AB_HD_INLINE const CornerQuad* env(int64_t e, GridShape s) const {
    return quads + e * s.voxels();
  }
};

struct PlainQuadLoad {
  AB_HD_INLINE CornerQuad operator()(const CornerQuad* p) const { return *p; }
};

// QuadLoad reads a CornerQuad (the CUDA kernels' through the read-only cache). `locate` finds the
// cell as the float field does; its floats are never read (so its Load never runs).
template <class QuadLoad = PlainQuadLoad, class Load = PlainLoad>
struct EsdfCornerQuadField {
  EsdfEnvField<Load> locate;
  const CornerQuad* quads = nullptr;  // this env's

  AB_HD_INLINE EsdfCell cell(Vec3 p) const { return locate.cell(p); }
  // corners in EsdfEnvField's order: c000, c100, c010, c110, c001, c101, c011, c111
  AB_HD_INLINE void load_corners(const EsdfCell& k, float* c) const {
    const QuadLoad load;
    const CornerQuad* q = quads + (k.c000 - locate.distance_m);
    const CornerQuad a = load(q), b = load(q + k.dx);  // dx: 1, or 0 in a grid one voxel wide
    c[0] = a.c, c[1] = b.c, c[2] = a.cy, c[3] = b.cy;
    c[4] = a.cz, c[5] = b.cz, c[6] = a.cyz, c[7] = b.cyz;
  }
  AB_HD_INLINE float operator()(Vec3 p) const {
    const EsdfCell k = cell(p);
    float c[8];
    load_corners(k, c);
    return blend_corners(c, k);
  }
};

// The quad field of an env, locating cells with that env's float field `locate`.
template <class QuadLoad = PlainQuadLoad, class Load = PlainLoad>
AB_HD_INLINE EsdfCornerQuadField<QuadLoad, Load> esdf_corner_quad_field(
    const EsdfEnvField<Load>& locate, const CornerQuadBatchView& q, int64_t env) {
  EsdfCornerQuadField<QuadLoad, Load> f;
  f.locate = locate;
  f.quads = q.env(env, locate.shape);
  return f;
}

// The quad of voxel (x, y, z) of one env's field `d` (the build's one rule, for both backends):
// a neighbour past the grid's last row or plane is the voxel's own row or plane, which only a
// grid one voxel deep along that axis ever reads (its cells' far corners are their near ones).
AB_HD_INLINE CornerQuad corner_quad_at(const float* d, GridShape s, int32_t x, int32_t y,
                                       int32_t z) {
  const int32_t y1 = y + 1 < s.ny ? y + 1 : y, z1 = z + 1 < s.nz ? z + 1 : z;
  CornerQuad q;
  q.c = d[s.index(x, y, z)];
  q.cy = d[s.index(x, y1, z)];
  q.cz = d[s.index(x, y, z1)];
  q.cyz = d[s.index(x, y1, z1)];
  return q;
}

}  // namespace aerobatch
