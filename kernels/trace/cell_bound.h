// An 8-bit lower bound of the trilinear ESDF per cell, for marching through free space with one
// byte a step instead of eight float corners (ARCHITECTURE.md: a reduced-precision copy that rounds
// conservatively).
//
// Cell (i, j, k) is the one whose base corner is voxel (i, j, k): corners i..i+1, j..j+1, k..k+1,
// clamped to the grid, exactly the eight that EsdfEnvField::cell() reads for a point in it. Its
// code is floor(min corner / quantum), 0..255, rounded down far enough that code * quantum is
// below the float interpolant anywhere in the cell (see cell_bound_code). A march that strides by
// bound / L instead of value / L is then as sound as the exact one: the interpolant is at least
// the bound at p, and it cannot fall faster than L along the ray.
//
// The bound holds on the whole cell, so a stride from a point in it can first go to where the ray
// leaves the cell and then bound / L further: the interpolant is at least the bound at that exit
// point. The bound is coarser than the value (the lowest corner, and a quantum); it is used while
// it reads at least `switch_m` (far from surfaces). Below that the exact field takes over: either
// the exact march's samples (march_sample), or, in a cell that touches an obstacle, the ray's
// crossing solved from the cell's corners (march_solve, kernels/trace/cell_crossing.h).
#pragma once

#include <cfloat>
#include <cmath>
#include <cstdint>
#include <type_traits>

#include "kernels/core/host_device.h"
#include "kernels/esdf/grid.h"
#include "kernels/trace/cell_crossing.h"
#include "kernels/trace/esdf_field.h"

namespace aerobatch {

constexpr int32_t kCellBoundMaxCode = 255;

// The codes of a batch: one byte per cell, laid out like the field, (n_envs, nz, ny, nx).
struct CellBoundBatchView {
  const uint8_t* code = nullptr;  // null: no bound, exact samples only
  float quantum_m = 0.0f;

  AB_HD_INLINE const uint8_t* env(int64_t e, GridShape s) const { return code + e * s.voxels(); }
};

// The code of a cell from its eight corners (any order). The float blend of EsdfEnvField rounds
// each of its seven lerps; a lerp result can sit a few ulps of the larger corner below the smaller
// one when the two differ by more than a factor of two (the difference is then inexact). The
// guard, 16 FLT_EPSILON of the corners' magnitudes, covers the seven roundings with room, and the
// final check makes the code's own product code * quantum (the form the march reads) no larger
// than the guarded minimum.
AB_HD_INLINE uint8_t cell_bound_code(const float* c, float quantum_m) {
  float lo = c[0], hi = fabsf(c[0]);
  for (int i = 1; i < 8; ++i) {
    lo = c[i] < lo ? c[i] : lo;
    hi = fabsf(c[i]) > hi ? fabsf(c[i]) : hi;
  }
  const float guarded = lo - 16.0f * FLT_EPSILON * hi;
  if (!(guarded > 0.0f)) return 0;  // also NaN
  float q = floorf(guarded / quantum_m);
  if (!(q < float(kCellBoundMaxCode))) q = float(kCellBoundMaxCode);
  int32_t code = int32_t(q);
  while (code > 0 && float(code) * quantum_m > guarded) --code;
  return uint8_t(code);
}

// The code of cell (i, j, k) of one env's field.
AB_HD_INLINE uint8_t cell_bound_code_at(const float* env_field, GridShape s, int32_t i, int32_t j,
                                        int32_t k, float quantum_m) {
  const int32_t i1 = i + 1 < s.nx ? i + 1 : i, j1 = j + 1 < s.ny ? j + 1 : j;
  const int32_t k1 = k + 1 < s.nz ? k + 1 : k;
  const float c[8] = {env_field[s.index(i, j, k)],   env_field[s.index(i1, j, k)],
                      env_field[s.index(i, j1, k)],  env_field[s.index(i1, j1, k)],
                      env_field[s.index(i, j, k1)],  env_field[s.index(i1, j, k1)],
                      env_field[s.index(i, j1, k1)], env_field[s.index(i1, j1, k1)]};
  return cell_bound_code(c, quantum_m);
}

// What sphere_trace asks of a bounded field at each march point: the bound where it is at least
// the switch (a coarse stride), else the exact value.
struct MarchSample {
  float value_m = 0.0f;
  bool exact = true;
  // the cell's bound (value_m itself when !exact) and how far along the ray the cell, where it
  // holds, goes on; 0 and 0 where the bound claims nothing
  float bound_m = 0.0f, reach_m = 0.0f;
  // march_solve in a cell that touches an obstacle: the cell's crossing was solved for
  // (kernels/trace/cell_crossing.h); t_m is the crossing, or past the cell where it has none
  bool solved = false, crossing = false;
  float t_m = 0.0f;
};

struct PlainByteLoad {
  AB_HD_INLINE uint8_t operator()(const uint8_t* p) const { return *p; }
};

// One env's field with its cells' bounds, for one trace at a time. operator() is the plain
// field's value, bit for bit, through the one-cell memo of EsdfCellMemoField: the probes and
// bisections near a hit mostly read one cell, so its corners load once. march_sample locates the
// cell once and reads its byte, and its corners only when the bound is below the switch.
// kSolve: the field has march_solve, and sphere_trace then solves in every cell that touches an
// obstacle (a type, not a flag, so that a kernel holds one kind of march loop).
template <class Load = PlainLoad, class ByteLoad = PlainByteLoad, bool kSolve = false>
struct EsdfBoundedField {
  EsdfCellMemoField<Load> exact;
  const uint8_t* code = nullptr;  // this env's codes
  float quantum_m = 0.0f;

  AB_HD_INLINE EsdfBoundedField(const EsdfEnvField<Load>& field, const uint8_t* env_code,
                                float quantum)
      : exact(field), code(env_code), quantum_m(quantum) {}
  AB_HD_INLINE float operator()(Vec3 p) const { return exact(p); }
  // inv_dir: 1 / the ray's direction, per axis (inf for a zero component)
  AB_HD_INLINE MarchSample march_sample(Vec3 p, Vec3 inv_dir, float switch_m) const {
    const EsdfCell k = exact.field.cell(p);
    return sample_located(k, code_of(k), inv_dir, switch_m);
  }

  // march_sample, except in a cell that touches an obstacle (code 0): there the ray's first
  // crossing inside the cell is solved for from its corners, on [t, min(cell exit, t_end)]. Where
  // there is none the march goes on from just past the cell, so that it never locates the same
  // cell again; a crossing in that sliver (2^-20 voxel plus a few ulps of t) is at the float
  // positions' own precision.
  template <bool kS = kSolve, std::enable_if_t<kS, int> = 0>
  AB_HD_INLINE MarchSample march_solve(Vec3 p, Vec3 dir, Vec3 inv_dir, float t, float t_end,
                                       float switch_m) const {
    const EsdfCell k = exact.field.cell(p);
    const uint8_t c = code_of(k);
    if (c > 0) return sample_located(k, c, inv_dir, switch_m);
    float corners[8];
    exact.field.load_corners(k, corners);
    const float res = exact.field.resolution_m;
    const float exit = cell_exit_raw_m(k, inv_dir);
    const float left = t_end - t;
    const CellCrossing x = first_crossing_in_cell(
        corners, k.wx, k.wy, k.wz, k.dx != 0 ? dir.x / res : 0.0f, k.dy != 0 ? dir.y / res : 0.0f,
        k.dz != 0 ? dir.z / res : 0.0f, exit < left ? exit : left);
    MarchSample s;
    s.solved = true;
    s.crossing = x.found;
    // past the exit by 2^-20 voxel plus 2^-21 of t (a few ulps of t): the next point is located
    // in the next cell, and t always grows
    s.t_m =
        x.found ? t + x.s : t + (exit + (res * 9.5367431640625e-07f + t * 4.76837158203125e-07f));
    return s;
  }

  AB_HD_INLINE uint8_t code_of(const EsdfCell& k) const {
    const ByteLoad load;
    return load(code + (k.c000 - exact.field.distance_m));
  }
  // the bound of located cell k (code c) where it reaches the switch, else the exact value
  AB_HD_INLINE MarchSample sample_located(const EsdfCell& k, uint8_t c, Vec3 inv_dir,
                                          float switch_m) const {
    MarchSample s;
    s.bound_m = float(c) * quantum_m;
    if (c > 0) s.reach_m = cell_exit_m(k, inv_dir);
    if (s.bound_m >= switch_m) {
      s.exact = false;
      s.value_m = s.bound_m;
      return s;
    }
    s.value_m = exact.at(k);
    return s;
  }

  // Distance along the ray from the located point to where it leaves the cell, rounded down by
  // 2^-16 of itself (more than the few ulps its float evaluation can be off). An axis the grid
  // has one voxel along (offset 0) never ends the cell: the field is constant along it.
  AB_HD_INLINE float cell_exit_m(const EsdfCell& k, Vec3 inv_dir) const {
    return cell_exit_raw_m(k, inv_dir) * 0.99998474121093750f;  // 1 - 2^-16
  }
  AB_HD_INLINE float cell_exit_raw_m(const EsdfCell& k, Vec3 inv_dir) const {
    const float res = exact.field.resolution_m;
    const auto axis = [res](float w, int64_t offset, float inv) {
      if (offset == 0) return INFINITY;
      const float gap = inv > 0.0f ? 1.0f - w : w;  // in voxels, >= 0
      return gap > 0.0f ? gap * res * fabsf(inv) : 0.0f;
    };
    const float ex = axis(k.wx, k.dx, inv_dir.x), ey = axis(k.wy, k.dy, inv_dir.y);
    const float ez = axis(k.wz, k.dz, inv_dir.z);
    const float e = ex < ey ? ex : ey;
    return e < ez ? e : ez;
  }
};

template <class Load, class ByteLoad, bool kSolve>
AB_HD_INLINE CellMemo* memo_state(EsdfBoundedField<Load, ByteLoad, kSolve>& f) {
  return &f.exact.memo;
}

}  // namespace aerobatch
