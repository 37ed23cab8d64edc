// One depth pixel: the ray of pixel (u, v) of camera `cam` on env `env`, traced through that env's
// field, turned into a depth (or range) reading with the sensor model applied. The portable kernel
// and the CUDA tiled kernel both call this, so they give the same floats.
//
// Conventions (the reference list; envs/sensors/depth_camera.h summarises it):
//  * value: metres along the optical axis (DepthMeasure::kAlongAxis, the default) or along the ray
//    (kAlongRay); kDepthNoReturn = 0 where there is no valid return, never NaN or inf;
//  * the ray starts at the camera centre; obstacles nearer than min_range still block it. The
//    trace looks for surfaces up to max_range; a reading (after noise) below min_range or beyond
//    max_range is "no return" (kDepthOutOfRange);
//  * the grid is the world: a ray is traced only inside the box of voxel centres and ends as
//    kDepthNoHit where it leaves it; a camera outside the box sees the box from outside (a ray
//    entering where the field is <= 0 hits at the box face);
//  * a camera inside an obstacle (field <= 0 at its centre) gives kDepthCameraInside on every
//    pixel: value 0 (the hit is at distance 0, below any range);
//  * a ray that takes max_steps march samples without a result: kDepthMaxSteps, value 0;
//  * a pose with a non-finite component or a zero quaternion: kDepthBadPose, value 0.
// Order of the sensor model: true value -> noise -> quantisation -> range check -> dropout.
#pragma once

#include <cstdint>

#include "kernels/core/host_device.h"
#include "kernels/core/vec3.h"
#include "kernels/render/depth_noise.h"
#include "kernels/render/pinhole.h"
#include "kernels/render/rigid_transform.h"
#include "kernels/trace/cell_bound.h"
#include "kernels/trace/esdf_corner_quads.h"
#include "kernels/trace/ray_box.h"
#include "kernels/trace/sphere_trace.h"

namespace aerobatch {

constexpr int32_t kMaxCamerasPerRig = 8;
constexpr float kDepthNoReturn = 0.0f;

// Per-pixel result codes (the optional status tensor). Only kDepthValid carries a nonzero value.
enum DepthStatus : uint8_t {
  kDepthValid = 0,         // a return within [min_range, max_range]
  kDepthNoHit = 1,         // nothing within max range inside the grid
  kDepthCameraInside = 2,  // the camera centre is inside an obstacle (field <= 0)
  kDepthMaxSteps = 3,      // the march ran out of steps
  kDepthOutOfRange = 4,    // a surface was found, but the reading lies outside [min, max] range
  kDepthDropout = 5,       // a valid return dropped by the noise model
  kDepthBadPose = 6,       // non-finite pose or zero quaternion
};

enum class DepthMeasure : int32_t { kAlongAxis = 0, kAlongRay = 1 };

struct DepthCameraModel {
  PinholeIntrinsics intrinsics;
  RigidTransform T_body_camera;  // identity: looking along body +x, image up along body +z
  float min_range_m = 0.0f, max_range_m = 20.0f;
};

// Everything a render launch needs besides the field and the poses. Trivially copyable: it goes
// to the device as a kernel argument (about 600 bytes).
struct DepthRenderParams {
  int32_t cameras = 1;
  int32_t width = 0, height = 0;  // shared by the rig: the output is (n_envs, cameras, H, W)
  DepthCameraModel camera[kMaxCamerasPerRig];
  DepthMeasure measure = DepthMeasure::kAlongAxis;
  DepthNoiseParams noise;
  SphereTraceParams trace;        // in metres (the host converts from voxels)
  bool per_ray_lipschitz = true;  // stride by 1 / |dir|_1 instead of trace.inv_lipschitz
  uint64_t first_env_index = 0;   // env e of the launch keys its noise as env first + e
  uint32_t frame = 0;
  CellBoundBatchView bound;  // code set: the march strides on these bounds far from surfaces
  // bounded march: solve for the crossing in the cells that touch an obstacle (EsdfBoundedField's
  // kSolve) instead of marching through them
  bool solve_surface_cells = false;
  bool cell_memo = false;     // exact march: consecutive samples in one cell load its corners once
  bool cell_slope = false;    // exact march: the cell-slope stride (kernels/trace/cell_slope.h)
  CornerQuadBatchView quads;  // set: the exact march reads each sample's corners as two quads
  int32_t tile_width = 4;     // CUDA kernels: a warp's tile is tile_width x (32 / tile_width)
  int32_t blocks_per_sm = 9;  // CUDA tiled kernel: compiled for this many blocks an SM (0: any)
};

struct DepthPixel {
  float value_m = kDepthNoReturn;
  uint8_t status = kDepthNoHit;
  uint16_t samples = 0;        // field evaluations spent on this ray
  uint16_t bound_samples = 0;  // march steps on the cell bounds (bounded march only)
};

AB_HD_INLINE bool finite_float(float x) { return x - x == 0.0f; }  // false for inf and NaN

AB_HD_INLINE bool pose_usable(const RigidTransform& T) {
  const Quat q = T.rotation;
  return finite_float(T.translation_m.x) && finite_float(T.translation_m.y) &&
         finite_float(T.translation_m.z) && finite_float(q.w) && finite_float(q.x) &&
         finite_float(q.y) && finite_float(q.z) &&
         (q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z) > 0.0f;
}

// Pose layout in memory: x, y, z, qw, qx, qy, qz (body to world).
AB_HD_INLINE RigidTransform pose_from_floats(float x, float y, float z, float qw, float qx,
                                             float qy, float qz) {
  RigidTransform T;
  T.translation_m = make_vec3(x, y, z);
  T.rotation = Quat{qw, qx, qy, qz};
  return T;
}

// One pixel's ray as a resumable trace. render_depth_pixel runs it to its end in one go; the
// CUDA lanes kernel (envs/sensors/depth_camera_tiled.cu) advances it a few march steps at a time
// on lanes that take the next ray as soon as theirs ends, so that a warp does not wait for its
// longest ray. A trace resumed where it stopped takes the same samples at the same points as one
// run straight through (each step of sphere_trace depends only on t), so the pixel is the same
// bits either way.
struct DepthRay {
  Vec3 origin_m, dir;
  float t_m = 0.0f, t_end_m = 0.0f;  // the next sample's t (the hit's once done), the far end
  float axis_cos = 1.0f;             // converts range along the ray to depth along the axis
  float inv_lipschitz = 0.0f;
  int32_t samples = 0, bound_samples = 0;
  TraceStatus status = TraceStatus::kMiss;  // the trace's, once done
  uint8_t early = kDepthValid;              // not kDepthValid: decided before any trace
  bool starts_at_camera = false;            // t_begin == 0: a start inside is the camera inside
  bool done = false;
};

AB_HD_INLINE DepthRay depth_ray_begin(Vec3 box_lo_m, Vec3 box_hi_m,
                                      const RigidTransform& T_world_body,
                                      const DepthRenderParams& p, int32_t cam, int32_t u,
                                      int32_t v) {
  DepthRay r;
  if (!pose_usable(T_world_body)) {
    r.early = kDepthBadPose;
    r.done = true;
    return r;
  }
  const DepthCameraModel& c = p.camera[cam];
  const RigidTransform T_world_camera = compose(T_world_body, c.T_body_camera);
  // the pixel's unit direction; its optical-axis component 1 / |dir| converts range to depth
  const Vec3 dir_camera = pixel_direction_camera(c.intrinsics, u, v);
  const float dir_norm = sqrtf(dot(dir_camera, dir_camera));
  r.axis_cos = 1.0f / dir_norm;
  r.dir = mat_mul(rotation_matrix(T_world_camera.rotation), dir_camera * r.axis_cos);
  r.origin_m = T_world_camera.translation_m;
  const float t_max =
      p.measure == DepthMeasure::kAlongAxis ? c.max_range_m * dir_norm : c.max_range_m;
  float t_begin = 0.0f;
  if (!clip_ray_to_box(r.origin_m, r.dir, box_lo_m, box_hi_m, t_max, &t_begin, &r.t_end_m)) {
    r.early = kDepthNoHit;
    r.done = true;
    return r;
  }
  r.t_m = t_begin;
  r.starts_at_camera = t_begin == 0.0f;
  r.inv_lipschitz = p.per_ray_lipschitz ? inv_l1_lipschitz(r.dir) : p.trace.inv_lipschitz;
  return r;
}

// Up to `steps` more march steps of r (each is one sample or one bound stride; a hit's probes
// and bisections are taken in the step that finds it), of a trace allowed p.trace.max_steps.
template <class Field>
AB_HD_INLINE void depth_ray_advance(DepthRay& r, const Field& field, const DepthRenderParams& p,
                                    int32_t steps) {
  const int32_t taken = r.samples + r.bound_samples;  // march steps so far: no probes yet
  const int32_t left = p.trace.max_steps - taken;
  SphereTraceParams tp = p.trace;
  tp.inv_lipschitz = r.inv_lipschitz;
  tp.max_steps = steps < left ? steps : left;
  const TraceResult tr = sphere_trace(field, r.origin_m, r.dir, r.t_m, r.t_end_m, tp);
  r.samples += tr.samples;
  r.bound_samples += tr.bound_samples;
  r.t_m = tr.t_m;
  if (tr.status == TraceStatus::kMaxSteps && tp.max_steps < left) return;  // goes on from t_m
  r.done = true;
  // a resumed trace's first sample inside is a hit there, as it is in one run straight through
  r.status = tr.status == TraceStatus::kStartInside && taken > 0 ? TraceStatus::kHit : tr.status;
}

// The pixel of a finished ray: the reading with the sensor model applied.
AB_HD_INLINE DepthPixel depth_ray_pixel(const DepthRay& r, const DepthRenderParams& p, int64_t env,
                                        int32_t cam, int32_t u, int32_t v) {
  DepthPixel out;
  if (r.early != kDepthValid) {
    out.status = r.early;
    return out;
  }
  out.samples = uint16_t(r.samples < 65535 ? r.samples : 65535);
  out.bound_samples = uint16_t(r.bound_samples < 65535 ? r.bound_samples : 65535);
  if (r.status == TraceStatus::kMiss) {
    out.status = kDepthNoHit;
    return out;
  }
  if (r.status == TraceStatus::kMaxSteps) {
    out.status = kDepthMaxSteps;
    return out;
  }
  if (r.status == TraceStatus::kStartInside && r.starts_at_camera) {
    out.status = kDepthCameraInside;
    return out;
  }
  // a hit, or a ray from outside the grid entering where the field is <= 0: a hit at the face
  const DepthCameraModel& c = p.camera[cam];
  const float true_value = p.measure == DepthMeasure::kAlongAxis ? r.t_m * r.axis_cos : r.t_m;

  float value = true_value, dropout_u = 1.0f;
  if (p.noise.random()) {
    const RandomStream pixels =
        depth_pixel_stream(p.noise.seed, p.first_env_index + uint64_t(env), p.frame);
    const uint64_t pixel =
        (uint64_t(cam) * uint64_t(p.height) + uint64_t(v)) * uint64_t(p.width) + uint64_t(u);
    const DepthPixelNoise n = depth_pixel_noise(pixels, pixel);
    value = apply_depth_noise(p.noise, true_value, n.normal);
    dropout_u = n.dropout_u;
  } else {
    value = apply_depth_noise(p.noise, true_value, 0.0f);  // quantisation only
  }
  // NaN fails every comparison, so only a finite reading in range is ever reported
  if (!(value > 0.0f && value >= c.min_range_m && value <= c.max_range_m)) {
    out.status = kDepthOutOfRange;
    return out;
  }
  if (dropout_u < p.noise.dropout_probability) {
    out.status = kDepthDropout;
    return out;
  }
  out.value_m = value;
  out.status = kDepthValid;
  return out;
}

template <class Field>
AB_HD_INLINE DepthPixel render_depth_pixel(const Field& field, Vec3 box_lo_m, Vec3 box_hi_m,
                                           const RigidTransform& T_world_body,
                                           const DepthRenderParams& p, int64_t env, int32_t cam,
                                           int32_t u, int32_t v) {
  DepthRay r = depth_ray_begin(box_lo_m, box_hi_m, T_world_body, p, cam, u, v);
  if (!r.done) depth_ray_advance(r, field, p, p.trace.max_steps);
  return depth_ray_pixel(r, p, env, cam, u, v);
}

// One pixel through the field its params name: the bounded march on params.bound's codes where
// set, else the exact march, its corners from params.quads where set, through the one-cell memo
// where params.cell_memo, with the cell-slope stride where params.cell_slope. Load, ByteLoad and
// QuadLoad read the field's floats, the codes and the quads (the portable body's plain loads; the
// bench's recording ones). The tiled CUDA kernels make the same choice once per launch, a kernel
// per field type.
template <class Load, class ByteLoad = PlainByteLoad, class QuadLoad = PlainQuadLoad>
AB_HD_INLINE DepthPixel render_depth_pixel_on(const EsdfEnvField<Load>& exact, GridShape shape,
                                              Vec3 box_lo_m, Vec3 box_hi_m,
                                              const RigidTransform& T_world_body,
                                              const DepthRenderParams& p, int64_t env, int32_t cam,
                                              int32_t u, int32_t v) {
  if (p.bound.code && p.solve_surface_cells)
    return render_depth_pixel(
        EsdfBoundedField<Load, ByteLoad, true>(exact, p.bound.env(env, shape), p.bound.quantum_m),
        box_lo_m, box_hi_m, T_world_body, p, env, cam, u, v);
  if (p.bound.code)
    return render_depth_pixel(
        EsdfBoundedField<Load, ByteLoad>(exact, p.bound.env(env, shape), p.bound.quantum_m),
        box_lo_m, box_hi_m, T_world_body, p, env, cam, u, v);
  if (p.quads.quads) {
    const EsdfCornerQuadField<QuadLoad, Load> q =
        esdf_corner_quad_field<QuadLoad>(exact, p.quads, env);
    if (p.cell_memo)
      return render_depth_pixel(CellMemoOf<EsdfCornerQuadField<QuadLoad, Load>>(q), box_lo_m,
                                box_hi_m, T_world_body, p, env, cam, u, v);
    return render_depth_pixel(q, box_lo_m, box_hi_m, T_world_body, p, env, cam, u, v);
  }
  if (p.cell_slope && p.cell_memo)
    return render_depth_pixel(with_cell_slope(EsdfCellMemoField<Load>(exact), exact.resolution_m),
                              box_lo_m, box_hi_m, T_world_body, p, env, cam, u, v);
  if (p.cell_slope)
    return render_depth_pixel(with_cell_slope(exact, exact.resolution_m), box_lo_m, box_hi_m,
                              T_world_body, p, env, cam, u, v);
  if (p.cell_memo)
    return render_depth_pixel(EsdfCellMemoField<Load>(exact), box_lo_m, box_hi_m, T_world_body, p,
                              env, cam, u, v);
  return render_depth_pixel(exact, box_lo_m, box_hi_m, T_world_body, p, env, cam, u, v);
}

}  // namespace aerobatch
