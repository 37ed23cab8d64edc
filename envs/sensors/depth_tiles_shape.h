// The pixel tile one warp of the CUDA depth kernels renders (envs/sensors/depth_tiles.cuh), for
// host code that models those warps (bench/render_warp_requests.h).
#pragma once

namespace aerobatch::depth_tiles {

constexpr int kTileW = 8, kTileH = 4;  // lane l renders pixel (l % kTileW, l / kTileW) of its tile

}  // namespace aerobatch::depth_tiles
