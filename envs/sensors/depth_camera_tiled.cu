// The CUDA-specialised depth renderer: the same per-pixel function as the portable body
// (render_depth_pixel), so the same floats, with a thread mapping and loads chosen for the GPU.
//
//  * A warp renders a pixel tile (4 x 8 by default, DepthRenderConfig::tile_width) instead of 32
//    pixels of one row: neighbouring rays of a 2-D tile take similar step counts (less
//    divergence) and touch the same voxels (more cache hits), whatever the image width.
//  * Field corners and poses are read through the read-only data cache (__ldg); the corner
//    addressing and every float operation are those of kernels/trace/esdf_field.h, in order.
//  * No 64-bit division per ray: one per tile.
// tests/test_render.cpp (run on a GPU machine) checks it bit for bit against the portable body.
#include <cuda_runtime.h>

#include <type_traits>

#include "envs/sensors/depth_camera.h"
#include "envs/sensors/depth_tiles.cuh"
#include "host/buffer.h"
#include "host/cuda_check.h"
#include "host/parallel_for.h"
#include "kernels/trace/esdf_field.h"

namespace aerobatch {

namespace {

using namespace depth_tiles;
constexpr int kWarpsPerBlock = 4;

// Loads through the read-only data cache: the field's floats and the bounds' bytes alike.
struct LdgLoad {
  template <class T>
  AB_HD_INLINE T operator()(const T* p) const {
#if defined(__CUDA_ARCH__)
    return __ldg(p);
#else
    return *p;
#endif
  }
};

// CornerQuads through the read-only data cache, as one 16-byte load.
struct LdgQuadLoad {
  AB_HD_INLINE CornerQuad operator()(const CornerQuad* p) const {
#if defined(__CUDA_ARCH__)
    const float4 q = __ldg(reinterpret_cast<const float4*>(p));
    return CornerQuad{q.x, q.y, q.z, q.w};
#else
    return *p;
#endif
  }
};

// Form: the field's GridForm (with_grid_form), fixed per launch, so that a sample's locate has no
// branch and its +x corners no address arithmetic
template <class Form>
struct ExactFieldOf {
  EsdfBatchView field;
  __device__ __forceinline__ EsdfEnvField<LdgLoad, Form> operator()(int64_t env) const {
    return esdf_env_field<LdgLoad, Form>(field, env);
  }
};

// the exact field with the cell-slope stride (DepthRenderConfig::cell_slope)
template <class Form>
struct SlopeFieldOf {
  EsdfBatchView field;
  __device__ __forceinline__ CellSlopeOf<EsdfEnvField<LdgLoad, Form>> operator()(
      int64_t env) const {
    return with_cell_slope(esdf_env_field<LdgLoad, Form>(field, env), field.resolution_m);
  }
};

// the exact field's kernels, which take DepthRenderConfig::blocks_per_sm's register budgets
template <class FieldOf>
constexpr bool kIsExactFieldOf = false;
template <class Form>
constexpr bool kIsExactFieldOf<ExactFieldOf<Form>> = true;
template <class Form>
constexpr bool kIsExactFieldOf<SlopeFieldOf<Form>> = true;

template <class Form>
struct MemoFieldOf {
  EsdfBatchView field;
  __device__ __forceinline__ CellMemoOf<EsdfEnvField<LdgLoad, Form>> operator()(int64_t env) const {
    return CellMemoOf<EsdfEnvField<LdgLoad, Form>>(esdf_env_field<LdgLoad, Form>(field, env));
  }
};

template <bool kSolve>
struct BoundedFieldOf {
  EsdfBatchView field;
  CellBoundBatchView bound;
  using Field = EsdfBoundedField<LdgLoad, LdgLoad, kSolve>;
  __device__ __forceinline__ Field operator()(int64_t env) const {
    return Field(esdf_env_field<LdgLoad>(field, env), bound.env(env, field.shape), bound.quantum_m);
  }
};

template <bool kMemo>
struct QuadFieldOf {
  EsdfBatchView field;
  CornerQuadBatchView quads;
  using Quad = EsdfCornerQuadField<LdgQuadLoad, LdgLoad>;
  __device__ __forceinline__ auto operator()(int64_t env) const {
    const Quad q =
        esdf_corner_quad_field<LdgQuadLoad>(esdf_env_field<LdgLoad>(field, env), quads, env);
    if constexpr (kMemo)
      return CellMemoOf<Quad>(q);
    else
      return q;
  }
};

// FieldOf: ExactFieldOf, MemoFieldOf, QuadFieldOf or BoundedFieldOf, one kernel each (the memo's
// and the bounded march's extra state would otherwise set the registers of all; the bounded
// march that solves and the one that does not have different loops).
// kMinBlocks: compiled for at least that many resident blocks an SM, which gives ptxas a register
// budget of 65536 / (128 kMinBlocks); 0: ptxas's own choice (DepthRenderConfig::blocks_per_sm).
template <class FieldOf, int kMinBlocks = 0>
__global__ void __launch_bounds__(32 * kWarpsPerBlock, kMinBlocks)
    depth_tiled_kernel(FieldOf field_of, Vec3 box_lo_m, Vec3 box_hi_m,
                       const float* __restrict__ poses, DepthRenderParams params, DepthOutputs out,
                       TileGrid g) {
  const int64_t stride = int64_t(gridDim.x) * kWarpsPerBlock;
  for (int64_t tile = int64_t(blockIdx.x) * kWarpsPerBlock + threadIdx.y; tile < g.n_tiles;
       tile += stride) {
    const int64_t image = tile / g.tiles_per_image;
    render_tile(field_of, box_lo_m, box_hi_m, poses, params, out, g, image,
                int32_t(tile - image * g.tiles_per_image));
  }
}

// One env's rays in one SM's L1 instead of spread over a few dozen SMs (a 64 x 48 image is one
// chunk); launched with the L1 carveout at its largest: the kernel uses no shared memory.
// kMinBlocks as for depth_tiled_kernel (blocks of kChunkWarps warps: 4 gives 64 registers).
template <class FieldOf, int kMinBlocks = 0>
__global__ void __launch_bounds__(32 * kChunkWarps, kMinBlocks)
    depth_chunk_kernel(FieldOf field_of, Vec3 box_lo_m, Vec3 box_hi_m,
                       const float* __restrict__ poses, DepthRenderParams params, DepthOutputs out,
                       TileGrid g) {
  render_chunks(field_of, box_lo_m, box_hi_m, poses, params, out, g);
}

// Warps whose lanes refill (render_lanes); `next` counts the rays taken.
template <class FieldOf>
__global__ void __launch_bounds__(32 * kWarpsPerBlock)
    depth_lanes_kernel(FieldOf field_of, Vec3 box_lo_m, Vec3 box_hi_m,
                       const float* __restrict__ poses, DepthRenderParams params, DepthOutputs out,
                       TileGrid g, unsigned long long* next, int32_t steps, int32_t refill_at) {
  render_lanes(field_of, box_lo_m, box_hi_m, poses, params, out, g, next, steps, refill_at);
}

template <class FieldOf>
void launch(const FieldOf& field_of, const EsdfBatchView& field, const float* poses_world_body,
            const DepthRenderParams& params, const DepthOutputs& out, DepthKernel kernel,
            int32_t lane_steps, int32_t lane_refill_at) {
  const TileGrid g = tile_grid(params, field.n_envs);
  if (g.n_tiles <= 0) return;
  if (kernel == DepthKernel::kLanes) {
    Buffer<unsigned long long> next(Backend::kCuda, 1);
    next.fill_bytes(0);
    // resident warps take rays until none are left; more blocks than fit only start late
    const int64_t blocks_needed = (g.n_tiles + kWarpsPerBlock - 1) / kWarpsPerBlock;
    const int64_t fit = int64_t(detail::cuda_grid_size_limit());
    const int blocks = int(blocks_needed < fit ? blocks_needed : fit);
    depth_lanes_kernel<<<blocks, dim3(32, kWarpsPerBlock)>>>(
        field_of, grid_centres_low_m(field), grid_centres_high_m(field), poses_world_body, params,
        out, g, next.data(), lane_steps, lane_refill_at);
    AEROBATCH_CUDA_CHECK_LAUNCH();
    AEROBATCH_CUDA_CHECK(cudaDeviceSynchronize());  // `next` is freed on return
    return;
  }
  // enough blocks to fill the device a few times over; the loops stride over the rest
  const int64_t limit = int64_t(detail::cuda_grid_size_limit()) * 2;
  if (kernel == DepthKernel::kChunked) {
    const auto chunked = [&](auto min_blocks) {
      constexpr int kMin = decltype(min_blocks)::value;
      static const bool carveout_set = [] {
        AEROBATCH_CUDA_CHECK(cudaFuncSetAttribute(
            depth_chunk_kernel<FieldOf, kMin>, cudaFuncAttributePreferredSharedMemoryCarveout, 0));
        return true;
      }();
      (void)carveout_set;
      const int blocks = int(g.n_chunks < limit ? g.n_chunks : limit);
      depth_chunk_kernel<FieldOf, kMin><<<blocks, dim3(32, kChunkWarps)>>>(
          field_of, grid_centres_low_m(field), grid_centres_high_m(field), poses_world_body, params,
          out, g);
    };
    // with a register budget (blocks_per_sm set), the exact field's chunks at a budget of 64
    // registers (ptxas takes 56)
    if constexpr (kIsExactFieldOf<FieldOf>) {
      if (params.blocks_per_sm != 0)
        chunked(std::integral_constant<int, 4>());
      else
        chunked(std::integral_constant<int, 0>());
    } else {
      chunked(std::integral_constant<int, 0>());
    }
  } else {
    const int64_t blocks_needed = (g.n_tiles + kWarpsPerBlock - 1) / kWarpsPerBlock;
    const int blocks = int(blocks_needed < limit ? blocks_needed : limit);
    const auto tiled = [&](auto min_blocks) {
      depth_tiled_kernel<FieldOf, decltype(min_blocks)::value>
          <<<blocks, dim3(32, kWarpsPerBlock)>>>(field_of, grid_centres_low_m(field),
                                                 grid_centres_high_m(field), poses_world_body,
                                                 params, out, g);
    };
    // the register budgets of DepthRenderConfig::blocks_per_sm, for the exact field's kernels
    if constexpr (kIsExactFieldOf<FieldOf>) {
      if (params.blocks_per_sm == 8)
        tiled(std::integral_constant<int, 8>());
      else if (params.blocks_per_sm == 9)
        tiled(std::integral_constant<int, 9>());
      else if (params.blocks_per_sm == 10)
        tiled(std::integral_constant<int, 10>());
      else
        tiled(std::integral_constant<int, 0>());
    } else {
      tiled(std::integral_constant<int, 0>());
    }
  }
  AEROBATCH_CUDA_CHECK_LAUNCH();
}

}  // namespace

namespace detail {

void render_depth_tiled_cuda(const EsdfBatchView& field, const float* poses_world_body,
                             const DepthRenderParams& params, const DepthOutputs& out,
                             DepthKernel kernel, int32_t lane_steps, int32_t lane_refill_at) {
  const auto go = [&](const auto& field_of) {
    launch(field_of, field, poses_world_body, params, out, kernel, lane_steps, lane_refill_at);
  };
  if (params.bound.code && params.solve_surface_cells)
    go(BoundedFieldOf<true>{field, params.bound});
  else if (params.bound.code)
    go(BoundedFieldOf<false>{field, params.bound});
  else if (params.quads.quads && params.cell_memo)
    go(QuadFieldOf<true>{field, params.quads});
  else if (params.quads.quads)
    go(QuadFieldOf<false>{field, params.quads});
  else if (params.cell_slope)
    with_grid_form(field, [&](auto form) { go(SlopeFieldOf<decltype(form)>{field}); });
  else if (params.cell_memo)
    with_grid_form(field, [&](auto form) { go(MemoFieldOf<decltype(form)>{field}); });
  else
    with_grid_form(field, [&](auto form) { go(ExactFieldOf<decltype(form)>{field}); });
}

}  // namespace detail

}  // namespace aerobatch
