// One env's trilinear ESDF as a field functor for sphere_trace: distance only, bit-identical to
// sample_distance() of kernels/esdf/trilinear.h (tests/test_render_trace.cpp checks it point by
// point, inside and outside the grid).
//
// Why not call sample_distance directly: it also forms the gradient (dead code here, but only if
// the compiler proves it), divides by the resolution three times per sample, computes eight
// 64-bit voxel indices, and loads through plain pointers. This one
//  * multiplies by 1 / resolution instead of dividing when the resolution is a power of two
//    (0.5 m, 0.25 m, 1 m...): x / 2^k and x * 2^-k are the same real number, so their correctly
//    rounded floats are the same (IEEE), and three divisions per sample go. Which of the two a
//    sample does is decided per sample (AnyGrid), or fixed by the field's GridForm for a kernel
//    that picks the form once per launch (with_grid_form) and so carries no branch per axis;
//  * addresses the eight corners as one base index plus offsets {0, dx} x {0, dy} x {0, dz}, which
//    depend on the grid's shape alone (an axis of one voxel has offset 0); a GridForm with
//    kWideX has dx = 1 in the type, so the +x corners load at an immediate offset;
//  * takes the load as a policy, so the CUDA kernel reads through the read-only cache (__ldg);
// and otherwise repeats trilinear.h's operations, in the same order.
#pragma once

#include <cmath>
#include <cstdint>

#include "kernels/core/host_device.h"
#include "kernels/core/sampling.h"
#include "kernels/esdf/grid.h"
#include "kernels/esdf/trilinear.h"
#include "kernels/trace/cell_slope.h"

namespace aerobatch {

struct PlainLoad {
  AB_HD_INLINE float operator()(const float* p) const { return *p; }
};

// How a field forms a point's grid coordinate (p - origin) / resolution: by the field's flag, per
// sample (kEither); by 1 / resolution (kMultiply, only for a power-of-two resolution: the same
// float); by the division (kDivide).
enum class GridScale : uint8_t { kEither, kMultiply, kDivide };

// What a kernel fixes about its batch's grid, so that a sample spends no instruction on it: how
// grid coordinates are formed, and (kWideX) that the grid is more than one voxel along x, so a
// cell's +x corners are the floats just after its -x ones. Only with_grid_form's forms (or
// AnyGrid, which fixes nothing) are right for a batch.
template <GridScale kScale, bool kWideX>
struct GridForm {
  static constexpr GridScale scale = kScale;
  static constexpr bool wide_x = kWideX;
};
using AnyGrid = GridForm<GridScale::kEither, false>;

namespace esdf_field_detail {

// trilinear_detail::locate with (p - origin) * inv_resolution for a power-of-two resolution
template <GridScale kScale>
AB_HD_INLINE trilinear_detail::Axis locate(float p_m, float origin_m, float resolution_m,
                                           float inv_resolution, bool pow2, int32_t n) {
  const float x = p_m - origin_m;
  float g;
  if constexpr (kScale == GridScale::kMultiply)
    g = x * inv_resolution;
  else if constexpr (kScale == GridScale::kDivide)
    g = x / resolution_m;
  else
    g = pow2 ? x * inv_resolution : x / resolution_m;
  return trilinear_detail::locate_grid(g, n);
}

// True when r = 2^k exactly (then 1 / r is exact too, for the resolutions a grid can have).
AB_HD_INLINE bool is_power_of_two(float r) {
  if (!(r > 0.0f)) return false;
  const uint32_t bits = sampling_detail::float_to_bits(r);
  const uint32_t exponent = (bits >> 23) & 0xFFu;
  return (bits & 0x7FFFFFu) == 0u && exponent > 1u && exponent < 253u;  // normal, 1/r normal
}

}  // namespace esdf_field_detail

// The cell a point's interpolant reads: the corner (i0, j0, k0), the offsets to the far corners
// (0 along an axis of one voxel), and the weights.
struct EsdfCell {
  const float* c000 = nullptr;
  int64_t dx = 0, dy = 0, dz = 0;
  float wx = 0.0f, wy = 0.0f, wz = 0.0f;
};

// The interpolant from a cell's corners (c000, c100, c010, c110, c001, c101, c011, c111) along x
// first, then y, then z: trilinear.h's order, so every field type gives its floats.
AB_HD_INLINE float blend_corners(const float* c, const EsdfCell& k) {
  const float wx = k.wx, wy = k.wy, wz = k.wz;
  const float c00 = c[0] + (c[1] - c[0]) * wx, c10 = c[2] + (c[3] - c[2]) * wx;
  const float c01 = c[4] + (c[5] - c[4]) * wx, c11 = c[6] + (c[7] - c[6]) * wx;
  const float c0 = c00 + (c10 - c00) * wy, c1 = c01 + (c11 - c01) * wy;
  return c0 + (c1 - c0) * wz;
}

// Form: the GridForm the field's batch has (AnyGrid for every batch; see with_grid_form).
template <class Load = PlainLoad, class Form = AnyGrid>
struct EsdfEnvField {
  const float* distance_m = nullptr;  // this env's (nz, ny, nx) field
  GridShape shape;
  float resolution_m = 0.0f;
  float inv_resolution = 0.0f;  // 1 / resolution_m, used only when that is exact
  bool resolution_pow2 = false;
  Vec3 origin_m;

  // the point's bracketing voxels and weights along each axis (trilinear.h's rule)
  AB_HD_INLINE void locate_axes(Vec3 p, trilinear_detail::Axis& ax, trilinear_detail::Axis& ay,
                                trilinear_detail::Axis& az) const {
    using esdf_field_detail::locate;
    constexpr GridScale kScale = Form::scale;
    ax = locate<kScale>(p.x, origin_m.x, resolution_m, inv_resolution, resolution_pow2, shape.nx);
    ay = locate<kScale>(p.y, origin_m.y, resolution_m, inv_resolution, resolution_pow2, shape.ny);
    az = locate<kScale>(p.z, origin_m.z, resolution_m, inv_resolution, resolution_pow2, shape.nz);
  }
  AB_HD_INLINE EsdfCell cell(Vec3 p) const {
    trilinear_detail::Axis ax, ay, az;
    locate_axes(p, ax, ay, az);
    const int64_t row = int64_t(shape.nx);
    const int64_t plane = row * shape.ny;
    EsdfCell k;
    k.c000 = distance_m + shape.index(ax.i0, ay.i0, az.i0);
    // i1 - i0: 1 along an axis of more than one voxel, else 0 (locate_grid's i0 is 0 there), so
    // the offsets are the grid's, the same for every point
    k.dx = Form::wide_x || shape.nx > 1 ? 1 : 0;
    k.dy = shape.ny > 1 ? row : 0;
    k.dz = shape.nz > 1 ? plane : 0;
    k.wx = ax.w;
    k.wy = ay.w;
    k.wz = az.w;
    return k;
  }
  // corners in the order c000, c100, c010, c110, c001, c101, c011, c111
  AB_HD_INLINE void load_corners(const EsdfCell& k, float* c) const {
    const Load load;
    const float* p = k.c000;
    c[0] = load(p), c[1] = load(p + k.dx);
    c[2] = load(p + k.dy), c[3] = load(p + k.dy + k.dx);
    c[4] = load(p + k.dz), c[5] = load(p + k.dz + k.dx);
    c[6] = load(p + k.dz + k.dy), c[7] = load(p + k.dz + k.dy + k.dx);
  }

  AB_HD_INLINE float operator()(Vec3 p) const {
    const EsdfCell k = cell(p);
    float c[8];
    load_corners(k, c);
    return blend_corners(c, k);
  }
};

// The one-cell memo's state: the base corner of the cell last read (null: none) and its corners.
// The key is the corner's address in the batch tensor, so it names the env as well as the cell:
// state carried from one trace to the next (the edge checker's refilling lanes, which pause a
// trace every few steps and take another edge when one ends) answers every later point right.
struct CellMemo {
  const float* key = nullptr;
  float corners[8] = {};
};

// A field with a one-cell memo, for one trace at a time: consecutive samples of a trace often
// read the same cell (53 % of the samples of 200,000 random edges of up to 2 m in dense-forest
// worlds of 0.5 m voxels), and then its eight corners are the ones already loaded. Same corners,
// same arithmetic: every value is bit for bit the inner field's, with fewer loads. The memo is
// keyed by the base corner's address alone: the offsets to the other seven are fixed per grid (one
// voxel along every axis of more than one voxel; a clamped point reads the first or last cell,
// whose base it shares with the points just inside), so any sequence of points is answered right,
// from any state a field of the same batch left.
// Field: `EsdfCell cell(Vec3) const` and `void load_corners(const EsdfCell&, float*) const`.
template <class Field>
struct CellMemoOf {
  Field field;
  mutable CellMemo memo;

  AB_HD_INLINE explicit CellMemoOf(const Field& f, const CellMemo& m = CellMemo())
      : field(f), memo(m) {}
  AB_HD_INLINE float operator()(Vec3 p) const { return at(field.cell(p)); }
  // the value at a point already located
  AB_HD_INLINE float at(const EsdfCell& k) const {
    if (k.c000 != memo.key) {
      field.load_corners(k, memo.corners);
      memo.key = k.c000;
    }
    return blend_corners(memo.corners, k);
  }
};
template <class Load = PlainLoad>
using EsdfCellMemoField = CellMemoOf<EsdfEnvField<Load>>;

namespace esdf_field_detail {

AB_HD_INLINE float max4_abs_diff(float a0, float a1, float b0, float b1, float c0, float c1,
                                 float d0, float d1) {
  const float x = fabsf(a1 - a0), y = fabsf(b1 - b0), z = fabsf(c1 - c0), w = fabsf(d1 - d0);
  const float m = x > y ? x : y, n = z > w ? z : w;
  return m > n ? m : n;
}

// how far along one axis the ray stays in the cell: to its far face, weight 1 moving up, 0 down;
// without end along an axis the ray does not move on
AB_HD_INLINE float axis_exit(float w, float dir, float per_weight_m) {
  return dir > 0.0f ? (1.0f - w) * per_weight_m : (dir < 0.0f ? w * per_weight_m : INFINITY);
}

}  // namespace esdf_field_detail

// The cell slope (kernels/trace/cell_slope.h) at a point located in cell k with corners c
// (blend_corners' order), given the value there. Inside one cell the interpolant's partial
// derivative along x is a bilinear blend of the cell's four x differences over the resolution, so
// it is at most the largest of them, and so on for y and z. The rounding of the products and sums
// is a few ulps: slope is raised and exit_m lowered by 2^-20 of themselves, so neither claims more
// than the real numbers allow.
AB_HD_INLINE CellSlope cell_slope(const float* c, const EsdfCell& k, float value_m,
                                  const CellSlopeRay& r, float inv_resolution) {
  using esdf_field_detail::axis_exit;
  using esdf_field_detail::max4_abs_diff;
  const float gx = max4_abs_diff(c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]);
  const float gy = max4_abs_diff(c[0], c[2], c[1], c[3], c[4], c[6], c[5], c[7]);
  const float gz = max4_abs_diff(c[0], c[4], c[1], c[5], c[2], c[6], c[3], c[7]);
  CellSlope s;
  s.value_m = value_m;
  s.slope = (r.abs_dir.x * gx + r.abs_dir.y * gy + r.abs_dir.z * gz) * inv_resolution *
            1.00000095367431641f;  // 1 + 2^-20
  const float ex = axis_exit(k.wx, r.dir.x, r.per_weight_m.x);
  const float ey = axis_exit(k.wy, r.dir.y, r.per_weight_m.y);
  const float ez = axis_exit(k.wz, r.dir.z, r.per_weight_m.z);
  float e = ex < ey ? ex : ey;
  e = ez < e ? ez : e;
  s.exit_m = e * 0.99999904632568359f;  // 1 - 2^-20
  return s;
}

// A field that also answers slope_sample (CellSlope at a point): sphere_trace then strides by the
// cell slope (EdgeCheckParams::cell_slope). The same values as the inner field, bit for bit.
// Field: EsdfEnvField or CellMemoOf<EsdfEnvField> (any Load and Form).
template <class Field>
struct CellSlopeOf {
  Field field;
  float inv_resolution;  // of the field's grid (1 / resolution, rounded: only the slope uses it)

  AB_HD_INLINE float operator()(Vec3 p) const { return field(p); }
  AB_HD_INLINE CellSlopeRay slope_ray(Vec3 dir) const {
    return cell_slope_ray(dir, resolution_of(field));
  }
  AB_HD_INLINE CellSlope slope_sample(Vec3 p, const CellSlopeRay& r) const {
    return sample(field, p, r);
  }

 private:
  template <class F>
  AB_HD_INLINE static float resolution_of(const F& f) {
    return f.resolution_m;
  }
  template <class F>
  AB_HD_INLINE static float resolution_of(const CellMemoOf<F>& f) {
    return f.field.resolution_m;
  }
  template <class F>
  AB_HD_INLINE CellSlope sample(const F& f, Vec3 p, const CellSlopeRay& r) const {
    const EsdfCell k = f.cell(p);
    float c[8];
    f.load_corners(k, c);
    return cell_slope(c, k, blend_corners(c, k), r, inv_resolution);
  }
  template <class F>
  AB_HD_INLINE CellSlope sample(const CellMemoOf<F>& f, Vec3 p, const CellSlopeRay& r) const {
    const EsdfCell k = f.field.cell(p);
    const float v = f.at(k);  // the memo now holds k's corners
    return cell_slope(f.memo.corners, k, v, r, inv_resolution);
  }
};

template <class Field>
AB_HD_INLINE CellSlopeOf<Field> with_cell_slope(const Field& f, float resolution_m) {
  return CellSlopeOf<Field>{f, 1.0f / resolution_m};
}

// A field's memo state, for a caller that carries it from one trace (or round of one) to the
// next: null for a field without a memo.
template <class Field>
AB_HD_INLINE CellMemo* memo_state(Field&) {
  return nullptr;
}
template <class Field>
AB_HD_INLINE CellMemo* memo_state(CellMemoOf<Field>& f) {
  return &f.memo;
}
template <class Field>
AB_HD_INLINE CellMemo* memo_state(CellSlopeOf<Field>& f) {
  return memo_state(f.field);
}

// The scale a batch's fields may fix: kMultiply for a power-of-two resolution, else kDivide.
AB_HD_INLINE GridScale grid_scale_of(const EsdfBatchView& v) {
  return esdf_field_detail::is_power_of_two(v.resolution_m) ? GridScale::kMultiply
                                                            : GridScale::kDivide;
}

// Calls f(Form()) with the GridForm that batch v has: a kernel launched from f, templated on the
// form, carries only that form's instructions (four instantiations, one of them run).
template <class F>
void with_grid_form(const EsdfBatchView& v, F&& f) {
  const bool wide_x = v.shape.nx > 1;
  if (grid_scale_of(v) == GridScale::kMultiply) {
    if (wide_x)
      f(GridForm<GridScale::kMultiply, true>());
    else
      f(GridForm<GridScale::kMultiply, false>());
  } else if (wide_x) {
    f(GridForm<GridScale::kDivide, true>());
  } else {
    f(GridForm<GridScale::kDivide, false>());
  }
}

// Form: AnyGrid, or the form with_grid_form gives for v.
template <class Load = PlainLoad, class Form = AnyGrid>
AB_HD_INLINE EsdfEnvField<Load, Form> esdf_env_field(const EsdfBatchView& v, int64_t env) {
  EsdfEnvField<Load, Form> f;
  f.distance_m = v.env(env);
  f.shape = v.shape;
  f.resolution_m = v.resolution_m;
  f.resolution_pow2 = esdf_field_detail::is_power_of_two(v.resolution_m);
  f.inv_resolution = f.resolution_pow2 ? 1.0f / v.resolution_m : 0.0f;
  f.origin_m = v.origin_m;
  return f;
}

// The box of voxel centres, where the interpolant is defined without clamping: the grid is the
// world, so rays end where they leave it (README "Conventions": nothing outside is an obstacle).
AB_HD_INLINE Vec3 grid_centres_low_m(const EsdfBatchView& v) { return v.origin_m; }
AB_HD_INLINE Vec3 grid_centres_high_m(const EsdfBatchView& v) {
  return v.origin_m +
         make_vec3(float(v.shape.nx - 1), float(v.shape.ny - 1), float(v.shape.nz - 1)) *
             v.resolution_m;
}

}  // namespace aerobatch
