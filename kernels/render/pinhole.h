// The pinhole camera model: which direction each pixel looks along, in the camera frame.
//
// Camera frame = the body frame convention (x forward, y left, z up): the optical axis is +x,
// image right is -y, image down is -z. With the identity body-to-camera transform the camera looks
// along body +x with image up along body +z. Pixel (u, v) (u = column from the left, v = row from
// the top) looks through its centre:
//   direction_camera = (1, -(u + 0.5 - cx) / fx, -(v + 0.5 - cy) / fy)
// The focal lengths are in pixels; a horizontal field of view becomes fx on the host (tan is a
// library transcendental and stays off kernel result paths).
#pragma once

#include <cstdint>

#include "kernels/core/host_device.h"
#include "kernels/core/vec3.h"

namespace aerobatch {

struct PinholeIntrinsics {
  int32_t width = 0, height = 0;  // pixels
  float fx_px = 0.0f, fy_px = 0.0f;
  float cx_px = 0.0f, cy_px = 0.0f;  // principal point, from the top-left image corner
};

// The direction through the centre of pixel (u, v), scaled so that its x (optical-axis) component
// is exactly 1: a point at parameter s along it lies at depth s.
AB_HD_INLINE Vec3 pixel_direction_camera(const PinholeIntrinsics& k, int32_t u, int32_t v) {
  return make_vec3(1.0f, -((float(u) + 0.5f) - k.cx_px) / k.fx_px,
                   -((float(v) + 0.5f) - k.cy_px) / k.fy_px);
}

}  // namespace aerobatch
