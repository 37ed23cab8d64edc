// Per-env flat-output references for the batched step: each env follows its own piecewise
// 7th-order polynomial trajectory (minimum snap, planners/trajectory/min_snap.h) in x, y, z and
// yaw, evaluated where it is used, inside the step, so no per-step host work scales with the
// batch. Structure of arrays, env index fastest:
//   coeff[((axis * max_segments + k) * 8 + j) * n + i]  multiplies tau^j on segment k of env i,
//   t_start[k * n + i], k = 0..n_segments[i]          segment k spans [t_start[k], t_start[k+1]),
// in float (the host solves in double and rounds once). Time is clamped to [0, total]: before
// the start the vehicle is held at the first point, after the end at the last (rest to rest, so
// the derivatives there are zero up to rounding). cos and sin of yaw come from det_sincos, so the
// reference is bitwise the same on the CPU and the GPU.
#pragma once

#include <cstdint>

#include "kernels/core/det_math.h"
#include "kernels/core/host_device.h"
#include "kernels/dynamics/flatness.h"

namespace aerobatch::dyn {

struct TrajectoryBatchView {
  const float* coeff = nullptr;
  const float* t_start = nullptr;
  const int32_t* n_segments = nullptr;
  int64_t n = 0;
  int32_t max_segments = 0;

  AB_HD_INLINE bool empty() const { return coeff == nullptr; }

  // value and derivatives 0..4 (per second) of one axis on segment k at normalised tau
  AB_HD_INLINE void eval_axis(int64_t i, int axis, int32_t k, float tau, float inv_dur,
                              float out[5]) const {
    float c[8];
    const int64_t base = (int64_t(axis) * max_segments + k) * 8;
    for (int j = 0; j < 8; ++j) c[j] = coeff[(base + j) * n + i];
    float scale = 1.0f;
    for (int r = 0; r < 5; ++r) {
      float acc = 0.0f;
      for (int j = 7; j >= r; --j) {
        float f = 1.0f;
        for (int m = 0; m < r; ++m) f = f * float(j - m);
        acc = acc * tau + f * c[j];
      }
      out[r] = acc * scale;
      scale = scale * inv_dur;
    }
  }

  AB_HD_INLINE FlatOutput<float> flat(int64_t i, float t) const {
    const int32_t m = n_segments[i];
    const float t0 = t_start[i], t_end = t_start[int64_t(m) * n + i];
    const float tc = t < t0 ? t0 : (t > t_end ? t_end : t);
    int32_t k = 0;
    while (k + 1 < m && !(tc < t_start[int64_t(k + 1) * n + i])) ++k;
    const float a = t_start[int64_t(k) * n + i], b = t_start[int64_t(k + 1) * n + i];
    const float inv_dur = 1.0f / (b - a);
    float tau = (tc - a) * inv_dur;
    if (tau > 1.0f) tau = 1.0f;
    float d[4][5];
    for (int axis = 0; axis < 4; ++axis) eval_axis(i, axis, k, tau, inv_dur, d[axis]);
    FlatOutput<float> f;
    f.p = v3(d[0][0], d[1][0], d[2][0]);
    f.v = v3(d[0][1], d[1][1], d[2][1]);
    f.a = v3(d[0][2], d[1][2], d[2][2]);
    f.j = v3(d[0][3], d[1][3], d[2][3]);
    f.s = v3(d[0][4], d[1][4], d[2][4]);
    double ys = 0.0, yc = 1.0;
    det_sincos(double(d[3][0]), &ys, &yc);
    f.yaw_c = float(yc);
    f.yaw_s = float(ys);
    f.yaw_rate = d[3][1];
    f.yaw_acc = d[3][2];
    return f;
  }
};

}  // namespace aerobatch::dyn
