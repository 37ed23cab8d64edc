// A small float 3-vector for host/device code. Operations are plain IEEE float arithmetic, written
// out so no compiler contracts them differently on the CPU and the GPU.
#pragma once

#include <cmath>

#include "kernels/core/host_device.h"

namespace aerobatch {

struct Vec3 {
  float x = 0.0f, y = 0.0f, z = 0.0f;
};

AB_HD_INLINE Vec3 make_vec3(float x, float y, float z) { return Vec3{x, y, z}; }
AB_HD_INLINE Vec3 operator+(Vec3 a, Vec3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
AB_HD_INLINE Vec3 operator-(Vec3 a, Vec3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
AB_HD_INLINE Vec3 operator*(Vec3 a, float s) { return {a.x * s, a.y * s, a.z * s}; }
AB_HD_INLINE float dot(Vec3 a, Vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
AB_HD_INLINE float norm(Vec3 a) { return sqrtf(dot(a, a)); }

}  // namespace aerobatch
