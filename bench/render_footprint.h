// What a depth render asks of memory, counted on the CPU: its rays replayed with loads that note
// each address. Per ray, the bytes requested (float corners, cell-bound codes); per image, the
// distinct 32-byte sectors touched. The sectors are the DRAM traffic of a kernel whose cache holds
// one image's working set (DepthKernel::kChunked renders an env's image on one SM for that), so
// sectors x images at copy bandwidth is a floor no kernel of this march can beat, and the
// requested bytes against it say how much the caches must absorb; a ray's own distinct sectors
// are what it costs the level below L1 when its neighbours share nothing with it.
#pragma once

#include <cstdint>

#include "envs/sensors/depth_camera.h"
#include "kernels/trace/cell_bound.h"

namespace aerobatch::bench {

struct RenderFootprint {
  int64_t images = 0, rays = 0;
  double float_bytes_per_ray = 0, code_bytes_per_ray = 0;  // requested, 4 B a corner, 1 B a code
  double sectors_per_ray = 0;  // distinct 32 B sectors one ray touches: its traffic past L1 when
                               // no other ray's loads left them there
  double float_sectors_per_image = 0, code_sectors_per_image = 0;  // distinct 32 B sectors
};

// field, poses and bound in CPU memory; the first `envs` envs of the batch, every camera.
RenderFootprint render_footprint(const EsdfBatchView& field, const float* poses_world_body,
                                 const DepthRenderConfig& config, const CellBoundBatchView& bound,
                                 int64_t envs);

}  // namespace aerobatch::bench
