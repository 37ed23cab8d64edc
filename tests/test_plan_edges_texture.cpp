// The fast edge checks (EdgeCheckParams::texture) on the worlds' texture atlas: every fetch within
// its stated error bound of the exact interpolant (dense reference in double, its own code); never
// "free" where dense sampling finds the clearance violated, over >= 1e5 random and grazing edges;
// verdicts near the exact march's; the same bits run to run, in region order or not. CUDA only
// (there is no CPU texture unit), but for the refusals, which run everywhere.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "envs/esdf_texture.h"
#include "host/buffer.h"
#include "host/device_info.h"
#include "host/error.h"
#include "planners/edge_check.h"
#include "tests/support/dense_edge_check.h"
#include "tests/support/forest_edges.h"

namespace aerobatch {
namespace {

using testing::d3;

TEST(EdgeCheck, TextureRefusedOffCudaAndWithOtherFields) {
  const testing::Worlds w = testing::forest_batch(Backend::kCpu);
  const std::vector<Vec3> a{make_vec3(5, 5, 5)}, b{make_vec3(6, 5, 5)};
  const std::vector<int32_t> env{0};
  EdgeCheckParams p;
  p.texture.texture = 1;  // any handle: refused before it is read
  try {
    check_edges_host(Backend::kCpu, testing::view_of(w), a, b, env, p);
    FAIL() << "a texture on the cpu backend was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("texture"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("cuda"), std::string::npos) << e.what();
  }
  CornerQuadBatchView quads;
  quads.quads = reinterpret_cast<const CornerQuad*>(&a[0]);
  p.quads = quads;
  EXPECT_THROW(check_edges_host(Backend::kCpu, testing::view_of(w), a, b, env, p), InputError);
}

#if AEROBATCH_WITH_CUDA

const TexturePrecision kPrecisions[] = {TexturePrecision::kFloat, TexturePrecision::kHalf};
const char* name_of(TexturePrecision p) { return p == TexturePrecision::kHalf ? "half" : "float"; }

TEST(EdgeCheck, TextureFetchWithinItsErrorBound) {
  if (!cuda_available()) GTEST_SKIP() << "no CUDA device";
  const testing::Worlds w = testing::forest_batch(Backend::kCuda);
  const std::vector<testing::DenseGrid> grids = testing::dense_grids(w);
  // points anywhere in the grid, on voxel centres and cell faces too, and some outside it
  std::mt19937_64 g(5);
  std::uniform_real_distribution<double> ux(-1.0, 40.5), uz(-1.0, 12.5);
  std::vector<Vec3> points;
  std::vector<int32_t> env;
  for (int i = 0; i < 1 << 20; ++i) {
    Vec3 p = make_vec3(float(ux(g)), float(ux(g)), float(uz(g)));
    if (i % 8 == 1) p.x = std::round(p.x * 2.0f) * 0.5f;  // on a voxel plane
    if (i % 8 == 2)
      p = make_vec3(std::round(p.x * 2) * 0.5f, std::round(p.y * 2) * 0.5f,
                    std::round(p.z * 2) * 0.5f);
    points.push_back(p);
    env.push_back(int32_t(i & 1));
  }
  const Buffer<Vec3> d_points = buffer_from_host(Backend::kCuda, points);
  const Buffer<int32_t> d_env = buffer_from_host(Backend::kCuda, env);
  const float resolution = testing::view_of(w).resolution_m;
  for (const TexturePrecision prec : kPrecisions) {
    SCOPED_TRACE(name_of(prec));
    const EsdfTexture atlas(testing::view_of(w), prec);
    Buffer<float> out(Backend::kCuda, int64_t(points.size()));
    out.fill_bytes(0xFF);  // NaN: a point left unwritten fails below
    atlas.fetch(d_points.data(), d_env.data(), int64_t(points.size()), out.data());
    const std::vector<float> got = out.to_host();
    double worst_ratio = 0.0, worst_m = 0.0;
    for (size_t i = 0; i < points.size(); ++i) {
      const double exact = testing::dense_distance(grids[size_t(env[i])], d3(points[i]));
      const double err = std::fabs(double(got[i]) - exact);
      const double bound = double(texture_error_bound_m(got[i], resolution, prec));
      ASSERT_TRUE(std::isfinite(got[i])) << "point " << i;
      ASSERT_LE(err, bound) << "point " << i << " fetch " << got[i] << " exact " << exact;
      worst_ratio = std::max(worst_ratio, err / bound);
      worst_m = std::max(worst_m, err);
    }
    // the fetch is not the exact interpolant (else this checks nothing), and the bound not slack
    // by orders of magnitude
    EXPECT_GT(worst_m, 1e-4);
    EXPECT_GT(worst_ratio, 0.1);
    std::printf("  %s: largest |fetch - exact| %.6f m, %.3f of its bound\n", name_of(prec), worst_m,
                worst_ratio);
  }
}

TEST(EdgeCheck, TextureSoundOnForestsIncludingGrazing) {
  if (!cuda_available()) GTEST_SKIP() << "no CUDA device";
  const testing::Worlds w = testing::forest_batch(Backend::kCuda);
  const std::vector<testing::DenseGrid> grids = testing::dense_grids(w);
  const testing::EdgeSet e = testing::forest_edges(80000, 99);
  ASSERT_GE(e.a.size(), 100000u);
  const EdgeCheckParams exact_params;
  const EdgeResults exact =
      check_edges_host(Backend::kCuda, testing::view_of(w), e.a, e.b, e.env, exact_params);
  for (const TexturePrecision prec : kPrecisions) {
    SCOPED_TRACE(name_of(prec));
    const EsdfTexture atlas(testing::view_of(w), prec);
    EdgeCheckParams p;
    p.texture = atlas.view();
    const EdgeResults r = check_edges_host(Backend::kCuda, testing::view_of(w), e.a, e.b, e.env, p);
    const int64_t free = testing::expect_sound(e, r, grids, p.clearance_m());
    EXPECT_GT(free, 20000);
    int64_t grazing_free = 0, to_blocked = 0, to_free = 0;
    for (size_t i = 80000; i < e.a.size(); ++i) grazing_free += r.free[i];
    EXPECT_GT(grazing_free, 1000);
    for (size_t i = 0; i < e.a.size(); ++i) {
      to_blocked += exact.free[i] && !r.free[i];
      to_free += !exact.free[i] && r.free[i];
      // a blocked edge's free length is where its trace stopped: within the edge
      const float len = std::sqrt(dot(e.b[i] - e.a[i], e.b[i] - e.a[i]));
      ASSERT_GE(r.free_length_m[i], 0.0f) << "edge " << i;
      ASSERT_LE(r.free_length_m[i], len * (1.0f + 1e-6f)) << "edge " << i;
      ASSERT_GE(r.samples[i], 1) << "edge " << i;
    }
    // the bound's few millimetres turn some grazing frees into blocks, and hardly any the other
    // way (a trace that samples elsewhere may pass where the exact one stopped on its threshold)
    EXPECT_LE(to_blocked + to_free, int64_t(e.a.size() / 50));
    EXPECT_LE(to_free, to_blocked);
    std::printf("  %s: %lld free, %lld exact-free now blocked, %lld exact-blocked now free\n",
                name_of(prec), (long long)free, (long long)to_blocked, (long long)to_free);
  }
}

TEST(EdgeCheck, TextureSameBitsRunToRunAndInRegionOrder) {
  if (!cuda_available()) GTEST_SKIP() << "no CUDA device";
  const testing::Worlds w = testing::forest_batch(Backend::kCuda);
  const testing::EdgeSet e = testing::forest_edges(60000, 3);
  const EsdfTexture atlas(testing::view_of(w), TexturePrecision::kHalf);
  EdgeCheckParams p;
  p.texture = atlas.view();
  const EdgeResults first =
      check_edges_host(Backend::kCuda, testing::view_of(w), e.a, e.b, e.env, p);
  struct Variant {
    const char* name;
    int32_t region_voxels, steps;
    bool partition;
  };
  for (const Variant v : {Variant{"again", 0, 2, false}, Variant{"region order 6", 6, 2, false},
                          Variant{"shares", 0, 2, true}, Variant{"whole traces", 0, 0, false}}) {
    SCOPED_TRACE(v.name);
    EdgeCheckParams q = p;
    q.lane_region_voxels = v.region_voxels;
    q.lane_steps = v.steps;
    q.lane_partition = v.partition;
    const EdgeResults r = check_edges_host(Backend::kCuda, testing::view_of(w), e.a, e.b, e.env, q);
    ASSERT_EQ(r.free, first.free);
    ASSERT_EQ(r.samples, first.samples);
    ASSERT_EQ(0, std::memcmp(r.free_length_m.data(), first.free_length_m.data(),
                             first.free_length_m.size() * sizeof(float)));
  }
  // an edge's result does not depend on the batch: the second half alone
  const size_t h = e.a.size() / 2;
  const std::vector<Vec3> a(e.a.begin() + h, e.a.end()), b(e.b.begin() + h, e.b.end());
  const std::vector<int32_t> env(e.env.begin() + h, e.env.end());
  const EdgeResults half = check_edges_host(Backend::kCuda, testing::view_of(w), a, b, env, p);
  for (size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(half.free[i], first.free[h + i]) << "edge " << h + i;
    ASSERT_EQ(half.samples[i], first.samples[h + i]) << "edge " << h + i;
  }
}

#endif  // AEROBATCH_WITH_CUDA

}  // namespace
}  // namespace aerobatch
