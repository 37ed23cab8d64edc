// The fast depth mode (texture atlas, hardware trilinear filtering) against the exact mode on
// forest worlds, ray by ray: the same statuses almost everywhere and depths within the filter's
// stated error. CUDA only (there is no CPU texture unit): skipped without a device.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "envs/families/params.h"
#include "envs/sensors/camera_pose.h"
#include "envs/sensors/depth_camera.h"
#include "envs/world_batch.h"
#include "host/buffer.h"
#include "host/device_info.h"
#if AEROBATCH_WITH_CUDA
#include "envs/sensors/depth_texture.h"
#endif

namespace aerobatch {
namespace {

#if AEROBATCH_WITH_CUDA

struct Image {
  std::vector<float> depth;
  std::vector<uint8_t> status;
};

TEST(RenderFast, MatchesTheExactModeOnForestWorlds) {
  if (!cuda_available()) GTEST_SKIP() << "no CUDA device";
  WorldSpec spec;
  spec.family = Family::kForest;
  spec.seed = 7;
  validate_world_spec(spec);
  const int64_t n = 37;  // not a square: the atlas has an empty tile
  const WorldBatch batch = WorldBatch::generate(Backend::kCuda, spec, 0, n);
  const Buffer<float> poses = buffer_from_host(Backend::kCuda, scenario_start_poses(batch));
  DepthRenderConfig c = single_camera_config(pinhole_from_hfov(61, 45, 90.0), 0.0f, 20.0f);
  c.cameras.push_back(c.cameras[0]);
  c.cameras[1].T_body_camera.rotation = Quat{0.70710678f, 0.0f, 0.0f, 0.70710678f};
  const int64_t rays = n * 2 * 61 * 45;
  auto render = [&](const EsdfTexture* atlas) {
    Buffer<float> depth(Backend::kCuda, rays);
    Buffer<uint8_t> status(Backend::kCuda, rays);
    depth.fill_bytes(0xFF);
    status.fill_bytes(0xFF);
    const DepthOutputs out{depth.data(), status.data(), nullptr};
    if (atlas)
      render_depth_fast(*atlas, poses.data(), c, 0, 0, out);
    else
      render_depth(Backend::kCuda, batch.view(), poses.data(), c, 0, 0, out);
    return Image{depth.to_host(), status.to_host()};
  };
  const Image exact = render(nullptr);
  for (const TexturePrecision p : {TexturePrecision::kFloat, TexturePrecision::kHalf}) {
    SCOPED_TRACE(p == TexturePrecision::kHalf ? "half" : "float");
    const EsdfTexture atlas(batch.view(), p);
    EXPECT_GE(int64_t(atlas.tiles_x()) * atlas.tiles_y(), n);
    const Image fast = render(&atlas);
    int64_t differs = 0, valid = 0;
    std::vector<float> diffs;
    for (int64_t i = 0; i < rays; ++i) {
      ASSERT_TRUE(std::isfinite(fast.depth[size_t(i)])) << i;  // every ray written
      ASSERT_LE(fast.status[size_t(i)], kDepthBadPose) << i;
      if (fast.status[size_t(i)] != exact.status[size_t(i)]) {
        ++differs;
        continue;
      }
      if (exact.status[size_t(i)] != kDepthValid) {
        EXPECT_EQ(fast.depth[size_t(i)], kDepthNoReturn) << i;
        continue;
      }
      ++valid;
      diffs.push_back(std::fabs(fast.depth[size_t(i)] - exact.depth[size_t(i)]));
    }
    EXPECT_LE(double(differs), 0.005 * double(rays));
    ASSERT_GT(valid, rays / 4);  // the forest is in view
    std::sort(diffs.begin(), diffs.end());
    // the weights' 1/256 voxel (2 mm at 0.5 m) and, for half, 2^-11 of the distance
    EXPECT_LE(diffs[size_t(0.5 * double(diffs.size()))], 0.005) << "median";
    EXPECT_LE(diffs[size_t(0.99 * double(diffs.size()))], 0.03) << "99th percentile";
  }
}

#else

TEST(RenderFast, MatchesTheExactModeOnForestWorlds) { GTEST_SKIP() << "a CPU-only build"; }

#endif

}  // namespace
}  // namespace aerobatch
