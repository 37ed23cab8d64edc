// The fast depth mode (opt-in, CUDA only): the batch's ESDF texture atlas (envs/esdf_texture.h),
// sampled with the texture unit's trilinear filtering instead of eight loads and seven lerps per
// sample. The exact mode (render_depth) stays the default.
//
// What changes against the exact mode is what a fetch reads (envs/esdf_texture.h). The march,
// hit threshold, probes and refinement are the exact mode's, on that field. Its depth differs
// from the exact mode's by a few millimetres on forest worlds (bench/RESULTS.md has the measured
// distribution), and the exact mode's guarantee (never past the interpolant's first crossing) is
// kept only up to that difference. GPU == CPU does not apply: there is no CPU texture unit, and
// render_depth_fast exists only in CUDA builds (AEROBATCH_WITH_CUDA).
#pragma once

#include <cstdint>

#include "envs/esdf_texture.h"
#include "envs/sensors/depth_camera.h"

namespace aerobatch {

// render_depth's fast counterpart: every camera of every env of the atlas in one launch (the
// chunked kernel's mapping), into `out` on the device. poses_world_body: (n_envs, 7) on the device.
void render_depth_fast(const EsdfTexture& atlas, const float* poses_world_body,
                       const DepthRenderConfig& config, uint64_t first_env_index, uint32_t frame,
                       const DepthOutputs& out);

}  // namespace aerobatch
