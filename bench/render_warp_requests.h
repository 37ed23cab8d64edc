// What the exact march's loads ask of the L1 cache, warp by warp, counted on the CPU. The rays are
// replayed with loads that note each address, grouped as the CUDA kernels group them (a warp per
// pixel tile of the config's tile_width, envs/sensors/depth_tiles.cuh) and stepped in lockstep,
// sample by sample: each load instruction of a sample is one request of the warp's lanes still
// marching, and the L1 serves it in as many 128-byte lines (and 32-byte sectors) as their addresses
// touch. An L1 takes about one line of a request a cycle, so lines a ray against the SMs' clock is
// a time no occupancy hides: what bounds a kernel whose rays scatter over the field.
//
// Three layouts of the same values are compared on the same samples, with and without the
// one-cell memo (a sample whose cell is its predecessor's loads nothing):
//   kFloatField  the float field as it is: eight 4-byte corner loads a sample;
//   kCornerPairs 8 bytes a voxel, its value and its +y neighbour's: four 8-byte loads a sample
//                (the voxel, its +x, +z and +x+z neighbours), 2x the field's memory;
//   kCornerQuads 16 bytes a voxel, its value and those of its +y, +z and +y+z neighbours: two
//                16-byte loads a sample (the voxel and its +x neighbour), 4x the field's memory;
//   kCellRecords 32 bytes a cell, its eight corners: two 16-byte loads of one sector, 8x.
// The numbers are the layouts' requests, not a kernel's: only the first exists. The lanes
// schedule keeps a warp on one image's rays (the kernel's chunks of consecutive tiles; at a
// chunk's end it goes on elsewhere, which the model does not follow), and a hit's probes and
// bisections count as samples of their own rounds.
#pragma once

#include <cstdint>

#include "envs/sensors/depth_camera.h"

namespace aerobatch::bench {

enum CornerLayout {
  kFloatField = 0,
  kCornerPairs = 1,
  kCornerQuads = 2,
  kCellRecords = 3,
  kCornerLayouts = 4
};

struct WarpRequests {
  double requests_per_ray = 0;  // load instructions a warp issues with a lane active, per ray
  double lines_per_ray = 0;     // distinct 128 B lines over those requests, per ray
  double sectors_per_ray = 0;   // distinct 32 B sectors over those requests, per ray
};

struct RenderWarpRequests {
  int64_t images = 0, rays = 0;
  double samples_per_ray = 0;
  double lockstep_samples_per_ray = 0;     // samples a warp steps through (its longest ray's), / 32
  WarpRequests layout[kCornerLayouts][2];  // [layout][0: no memo, 1: one-cell memo]
  // the same for the lanes kernel's schedule (DepthKernel::kLanes): a warp whose lanes take an
  // image's rays in order, rounds of kLaneSteps samples, lanes whose rays have ended taking the
  // next ones once kRefillAt[f] of them wait (DepthRenderConfig::lane_refill_at)
  static constexpr int kLaneSteps = 2;
  static constexpr int kRefillAt[2] = {1, 16};
  double lanes_lockstep_samples_per_ray[2] = {0, 0};
  WarpRequests lanes[2][kCornerLayouts][2];
};

// The exact march of `config` (its memo and bound settings ignored) over the first `envs` envs,
// every camera; field and poses in CPU memory.
RenderWarpRequests render_warp_requests(const EsdfBatchView& field, const float* poses_world_body,
                                        const DepthRenderConfig& config, int64_t envs);

const char* corner_layout_name(int layout);

}  // namespace aerobatch::bench
