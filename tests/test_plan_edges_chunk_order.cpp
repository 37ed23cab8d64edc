// The refilling lanes' chunk order (EdgeCheckParams::lane_sort_chunk, planners/edge_chunk_order.h):
// every chunk of the batch a permutation of its own edges, sorted by world and then by the 8 x 8
// column of the first endpoint (the rule restated here, not the library's key), edges of a bad
// env last; and the lanes that take the edges in that order give the CPU's results bit for bit in
// every field form, for a batch grouped by world and one whose worlds alternate. Bad values are
// refused on every backend.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "envs/esdf_texture.h"
#include "host/error.h"
#include "planners/edge_check.h"
#include "planners/edge_chunk_order.h"
#include "tests/support/backends.h"
#include "tests/support/forest_edges.h"

namespace aerobatch {
namespace {

using testing::EdgeSet;
using testing::forest_batch;
using testing::forest_edges;
using testing::view_of;
using testing::Worlds;

#if AEROBATCH_WITH_CUDA
// e's edges grouped by world, in their order within each (the bench's batch layout)
EdgeSet grouped_by_world(const EdgeSet& e) {
  EdgeSet g;
  for (int32_t world = 0; world < 2; ++world)
    for (size_t i = 0; i < e.a.size(); ++i)
      if (e.env[i] == world) {
        g.a.push_back(e.a[i]);
        g.b.push_back(e.b[i]);
        g.env.push_back(world);
      }
  return g;
}
#endif

TEST(EdgeChunkOrder, BadValuesAreRefused) {
  const Worlds w = forest_batch(Backend::kCpu);
  const EdgeSet e = forest_edges(10, 3);
  for (const int32_t chunk : {-1, 1, 1024, 4095, 16384}) {
    EdgeCheckParams p;
    p.lane_sort_chunk = chunk;
    try {
      check_edges_host(Backend::kCpu, view_of(w), e.a, e.b, e.env, p);
      ADD_FAILURE() << "lane_sort_chunk " << chunk << " was accepted";
    } catch (const InputError& err) {
      EXPECT_EQ(err.field(), "lane_sort_chunk");
      EXPECT_EQ(err.value(), std::to_string(chunk));
    }
  }
  EdgeCheckParams p;
  p.lane_sort_chunk = 4096;
  p.lane_region_voxels = 6;
  EXPECT_THROW(check_edges_host(Backend::kCpu, view_of(w), e.a, e.b, e.env, p), InputError);
  p.lane_region_voxels = 0;  // allowed; the CPU has no lanes, so it changes nothing there
  const EdgeResults r = check_edges_host(Backend::kCpu, view_of(w), e.a, e.b, e.env, p);
  const EdgeResults want = check_edges_host(Backend::kCpu, view_of(w), e.a, e.b, e.env, {});
  testing::expect_same_results(r, want, "lane_sort_chunk on the cpu");
}

TEST(EdgeChunkOrder, CudaSortsEachChunkByWorldAndColumn) {
  if (!cuda_available()) GTEST_SKIP() << "no CUDA device";
#if AEROBATCH_WITH_CUDA
  const Worlds gpu = forest_batch(Backend::kCuda);
  const EsdfBatchView v = view_of(gpu);
  EdgeSet e = forest_edges(30000, 23);  // its worlds alternate: every chunk holds both
  const float nan = std::nanf("");
  const std::vector<Vec3> odd = {make_vec3(-5.0f, 3.0f, 1.0f), make_vec3(100.0f, -7.0f, 2.0f),
                                 make_vec3(20.0f, 1e30f, -4.0f), make_vec3(nan, 12.0f, 3.0f),
                                 make_vec3(7.0f, nan, nan)};
  for (size_t k = 0; k < odd.size(); ++k) {
    e.a.insert(e.a.begin() + 1000 * k, odd[k]);
    e.b.insert(e.b.begin() + 1000 * k, make_vec3(1.0f, 1.0f, 1.0f));
    e.env.insert(e.env.begin() + 1000 * k, int32_t(k % 2));
  }
  e.env[5] = 7;  // out of range: last in its chunk
  e.env[2500] = -1;
  e.env[9000] = 2;
  // the rule in the device's float arithmetic (no contraction on either side), so that points a
  // rounding away from a voxel boundary fall on the same side
  const float inv_resolution = 1.0f / v.resolution_m;
  const auto column = [&](float p, float origin, int32_t count) {
    const float f = (p - origin) * inv_resolution + 0.5f;
    if (!(f >= 0.0f)) return int64_t(0);
    return (f >= float(count - 1) ? int64_t(count - 1) : int64_t(f)) / 8;
  };
  const int64_t columns_x = (v.shape.nx + 7) / 8, columns_y = (v.shape.ny + 7) / 8;
  const auto key = [&](const EdgeSet& s, int64_t i) {
    const int32_t world = s.env[size_t(i)];
    if (world < 0 || world >= v.n_envs) return v.n_envs * columns_x * columns_y;
    const Vec3 p = s.a[size_t(i)];
    return (int64_t(world) * columns_y + column(p.y, v.origin_m.y, v.shape.ny)) * columns_x +
           column(p.x, v.origin_m.x, v.shape.nx);
  };
  for (const bool grouped : {false, true}) {
    const EdgeSet s = grouped ? grouped_by_world(e) : e;
    const int64_t n = int64_t(s.a.size());
    Buffer<Vec3> da = buffer_from_host(Backend::kCuda, s.a),
                 db = buffer_from_host(Backend::kCuda, s.b);
    Buffer<int32_t> denv = buffer_from_host(Backend::kCuda, s.env);
    for (const int32_t chunk : {2048, 4096, 8192}) {
      const std::string what =
          std::string(grouped ? "grouped" : "alternating") + ", chunk " + std::to_string(chunk);
      for (const int64_t count : {n, int64_t(chunk), int64_t(chunk) - 1, int64_t(1)}) {
        Buffer<int32_t> order_buffer = detail::order_edges_in_chunks_cuda(
            v, EdgeBatchView{da.data(), db.data(), denv.data(), count}, chunk);
        const std::vector<int32_t> order = order_buffer.to_host();
        ASSERT_EQ(int64_t(order.size()), count) << what;
        std::vector<char> seen(size_t(count), 0);
        for (int64_t k = 0; k < count; ++k) {
          const int64_t first = k / chunk * chunk, i = order[size_t(k)];
          ASSERT_TRUE(i >= first && i < std::min(count, first + chunk))
              << what << ", " << count << " edges: position " << k << " holds edge " << i;
          ASSERT_FALSE(seen[size_t(i)]) << what << ": edge " << i << " twice";
          seen[size_t(i)] = 1;
          if (k > first)
            ASSERT_GE(key(s, i), key(s, order[size_t(k - 1)]))
                << what << ", " << count << " edges: position " << k;
        }
      }
    }
  }
  EXPECT_THROW(detail::order_edges_in_chunks_cuda(v, EdgeBatchView{}, 1000), InputError);
#endif
}

// The lanes in the chunk order: the CPU's bits for the march (memo on and off, the cell slope),
// the probes (with and without the slope), one counter or a share a block, every chunk size; the
// texture atlas's bits as in the batch's order
TEST(EdgeChunkOrder, CudaLanesEqualTheCpu) {
  if (!cuda_available()) GTEST_SKIP() << "no CUDA device";
#if AEROBATCH_WITH_CUDA
  const Worlds cpu = forest_batch(Backend::kCpu), gpu = forest_batch(Backend::kCuda);
  const EdgeSet alternating = forest_edges(kLaneMinEdges + 9876, 29);
  for (const bool grouped : {false, true}) {
    const EdgeSet e = grouped ? grouped_by_world(alternating) : alternating;
    const std::string order = grouped ? "grouped" : "alternating";
    for (const int form : {0, 1, 2, 3, 4}) {
      EdgeCheckParams p;
      p.cell_memo = form != 1;
      p.cell_slope = form == 2 || form == 4;
      p.probe_points = form >= 3 ? 2 : 0;
      const EdgeResults want = check_edges_host(Backend::kCpu, view_of(cpu), e.a, e.b, e.env, p);
      for (const int32_t chunk : {2048, 4096, 8192})
        for (const bool shares : {false, true}) {
          p.lane_sort_chunk = chunk;
          p.lane_partition = shares;
          const EdgeResults r = check_edges_host(Backend::kCuda, view_of(gpu), e.a, e.b, e.env, p);
          testing::expect_same_results(r, want,
                                       order + ", form " + std::to_string(form) + ", chunk " +
                                           std::to_string(chunk) + (shares ? ", shares" : ""));
        }
    }
    const EsdfTexture atlas(view_of(gpu), TexturePrecision::kHalf);
    EdgeCheckParams p;
    p.texture = atlas.view();
    const EdgeResults want = check_edges_host(Backend::kCuda, view_of(gpu), e.a, e.b, e.env, p);
    p.lane_sort_chunk = 4096;
    p.lane_partition = true;
    const EdgeResults r = check_edges_host(Backend::kCuda, view_of(gpu), e.a, e.b, e.env, p);
    testing::expect_same_results(r, want, order + ", texture half, chunk 4096, shares");
  }
#endif
}

}  // namespace
}  // namespace aerobatch
