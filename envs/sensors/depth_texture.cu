// The texture atlas of the fast depth mode (envs/sensors/depth_texture.h): env e is the tile
// (e % tiles_x, e / tiles_x) of one 3-D array of (tiles_x nx) x (tiles_y ny) x nz texels, so one
// texture object serves the batch. Tiles are laid out near-square: texel coordinates stay below
// a few thousand, where a float still resolves 1/1024 of a texel (finer than the filter's 1/256).
// Rays never leave the box of voxel centres, and coordinates are clamped to it, so the filter's
// weight on a neighbouring tile's texel is exactly zero.
#include <cuda_fp16.h>
#include <cuda_runtime.h>

#include <cmath>
#include <string>

#include "envs/sensors/depth_texture.h"
#include "envs/sensors/depth_tiles.cuh"
#include "host/buffer.h"
#include "host/cuda_check.h"
#include "host/error.h"
#include "host/memory.h"
#include "host/parallel_for.h"
#include "kernels/trace/esdf_field.h"

namespace aerobatch {

namespace {

using namespace depth_tiles;

__device__ __forceinline__ float clamp_to_centres(float g, int32_t n) {
  g = g > 0.0f ? g : 0.0f;  // also maps NaN to 0
  return g < float(n - 1) ? g : float(n - 1);
}

// One env's tile as a field functor for sphere_trace: the voxel coordinate as the exact field
// computes it, then one filtered fetch (texel centres sit at integer + 0.5).
struct TextureEnvField {
  cudaTextureObject_t tex;
  float offset_x, offset_y;  // the tile's first texel + 0.5
  GridShape shape;
  Vec3 origin_m;
  float resolution_m, inv_resolution;
  bool resolution_pow2;

  __device__ __forceinline__ float coord(float p, float o, int32_t n) const {
    return clamp_to_centres(resolution_pow2 ? (p - o) * inv_resolution : (p - o) / resolution_m, n);
  }
  __device__ __forceinline__ float operator()(Vec3 p) const {
    const float gx = coord(p.x, origin_m.x, shape.nx) + offset_x;
    const float gy = coord(p.y, origin_m.y, shape.ny) + offset_y;
    const float gz = coord(p.z, origin_m.z, shape.nz) + 0.5f;
    return tex3D<float>(tex, gx, gy, gz);
  }
};

struct TextureFieldOf {
  cudaTextureObject_t tex;
  int32_t tiles_x;
  GridShape shape;
  Vec3 origin_m;
  float resolution_m, inv_resolution;
  bool resolution_pow2;

  __device__ __forceinline__ TextureEnvField operator()(int64_t env) const {
    const int32_t tx = int32_t(env % tiles_x), ty = int32_t(env / tiles_x);
    return TextureEnvField{tex,
                           float(tx * shape.nx) + 0.5f,
                           float(ty * shape.ny) + 0.5f,
                           shape,
                           origin_m,
                           resolution_m,
                           inv_resolution,
                           resolution_pow2};
  }
};

__global__ void __launch_bounds__(32 * kChunkWarps)
    depth_texture_kernel(TextureFieldOf field_of, Vec3 box_lo_m, Vec3 box_hi_m,
                         const float* __restrict__ poses, DepthRenderParams params,
                         DepthOutputs out, TileGrid g) {
  render_chunks(field_of, box_lo_m, box_hi_m, poses, params, out, g);
}

// The atlas in linear order (texel (X, Y, z) at (z H + Y) W + X), texels of no env set to 0.
template <class T>
__global__ void pack_atlas_kernel(EsdfBatchView field, int32_t tiles_x, int64_t width,
                                  int64_t height, int64_t texels, T* out) {
  for (int64_t i = int64_t(blockIdx.x) * blockDim.x + threadIdx.x; i < texels;
       i += int64_t(gridDim.x) * blockDim.x) {
    const int64_t X = i % width, Y = (i / width) % height, z = i / (width * height);
    const int64_t tx = X / field.shape.nx, ty = Y / field.shape.ny;
    const int64_t env = ty * tiles_x + tx;
    float v = 0.0f;
    if (tx < tiles_x && env < field.n_envs)
      v = field.env(env)[field.shape.index(int32_t(X - tx * field.shape.nx),
                                           int32_t(Y - ty * field.shape.ny), int32_t(z))];
    if constexpr (sizeof(T) == 2)
      out[i] = __float2half_rn(v);
    else
      out[i] = v;
  }
}

}  // namespace

DepthTextureField::DepthTextureField(const EsdfBatchView& field, DepthFieldPrecision precision)
    : field_(field), precision_(precision) {
  const int64_t n = field.n_envs;
  const GridShape s = field.shape;
  if (n <= 0) return;
  int dev = 0;
  AEROBATCH_CUDA_CHECK(cudaGetDevice(&dev));
  cudaDeviceProp prop{};
  AEROBATCH_CUDA_CHECK(cudaGetDeviceProperties(&prop, dev));
  const int64_t max_tx = prop.maxTexture3D[0] / s.nx, max_ty = prop.maxTexture3D[1] / s.ny;
  if (s.nz > prop.maxTexture3D[2] || max_tx < 1 || max_ty < 1 || n > max_tx * max_ty)
    throw InputError("--count", std::to_string(n),
                     "at most " + std::to_string(max_tx * max_ty) +
                         " envs of this grid in the fast mode's texture atlas");
  int64_t tx = int64_t(std::ceil(std::sqrt(double(n))));
  tx = tx < max_tx ? tx : max_tx;
  int64_t ty = (n + tx - 1) / tx;
  tiles_x_ = int32_t(tx);
  tiles_y_ = int32_t(ty);
  const int64_t width = tx * s.nx, height = ty * s.ny, depth = s.nz;
  const int64_t texels = width * height * depth;
  const size_t elem = precision == DepthFieldPrecision::kHalf ? 2 : 4;
  // the array and its staging copy live at once
  require_memory(Backend::kCuda, 2u * uint64_t(texels) * elem, "--count",
                 std::to_string(n) + " envs in the fast mode's texture atlas");
  const cudaChannelFormatDesc desc = precision == DepthFieldPrecision::kHalf
                                         ? cudaCreateChannelDescHalf()
                                         : cudaCreateChannelDesc<float>();
  cudaArray_t array = nullptr;
  AEROBATCH_CUDA_CHECK(cudaMalloc3DArray(&array, &desc, make_cudaExtent(width, height, depth)));
  array_ = array;
  bytes_ = texels * int64_t(elem);
  try {  // a constructor that throws runs no destructor: free the array here
    Buffer<uint8_t> staging(Backend::kCuda, bytes_);
    const int blocks = detail::cuda_grid_size_limit();
    if (elem == 2)
      pack_atlas_kernel<<<blocks, 256>>>(field, tiles_x_, width, height, texels,
                                         reinterpret_cast<__half*>(staging.data()));
    else
      pack_atlas_kernel<<<blocks, 256>>>(field, tiles_x_, width, height, texels,
                                         reinterpret_cast<float*>(staging.data()));
    AEROBATCH_CUDA_CHECK_LAUNCH();
    cudaMemcpy3DParms copy{};
    copy.srcPtr =
        make_cudaPitchedPtr(staging.data(), size_t(width) * elem, size_t(width), size_t(height));
    copy.dstArray = array;
    copy.extent = make_cudaExtent(width, height, depth);
    copy.kind = cudaMemcpyDeviceToDevice;
    AEROBATCH_CUDA_CHECK(cudaMemcpy3D(&copy));
  } catch (...) {
    cudaFreeArray(array);
    array_ = nullptr;
    throw;
  }
  cudaResourceDesc res{};
  res.resType = cudaResourceTypeArray;
  res.res.array.array = array;
  cudaTextureDesc td{};
  td.addressMode[0] = td.addressMode[1] = td.addressMode[2] = cudaAddressModeClamp;
  td.filterMode = cudaFilterModeLinear;
  td.readMode = cudaReadModeElementType;
  td.normalizedCoords = 0;
  cudaTextureObject_t tex = 0;
  const cudaError_t created = cudaCreateTextureObject(&tex, &res, &td, nullptr);
  if (created != cudaSuccess) {
    cudaFreeArray(array);
    array_ = nullptr;
    AEROBATCH_CUDA_CHECK(created);
  }
  texture_ = uint64_t(tex);
}

DepthTextureField::~DepthTextureField() {
  if (texture_) cudaDestroyTextureObject(cudaTextureObject_t(texture_));
  if (array_) cudaFreeArray(static_cast<cudaArray_t>(array_));
}

void render_depth_fast(const DepthTextureField& atlas, const float* poses_world_body,
                       const DepthRenderConfig& config, uint64_t first_env_index, uint32_t frame,
                       const DepthOutputs& out) {
  const EsdfBatchView& field = atlas.field();
  const DepthRenderParams params =
      depth_render_params(config, field.resolution_m, first_env_index, frame);
  if (field.n_envs <= 0) return;
  if (!out.depth_m || !poses_world_body)
    throw std::invalid_argument("render_depth_fast: null poses or depth output");
  const TileGrid g = tile_grid(params, field.n_envs);
  const bool pow2 = esdf_field_detail::is_power_of_two(field.resolution_m);
  const TextureFieldOf field_of{cudaTextureObject_t(atlas.texture()),
                                atlas.tiles_x(),
                                field.shape,
                                field.origin_m,
                                field.resolution_m,
                                pow2 ? 1.0f / field.resolution_m : 0.0f,
                                pow2};
  const int64_t limit = int64_t(detail::cuda_grid_size_limit()) * 2;
  const int blocks = int(g.n_chunks < limit ? g.n_chunks : limit);
  depth_texture_kernel<<<blocks, dim3(32, kChunkWarps)>>>(field_of, grid_centres_low_m(field),
                                                          grid_centres_high_m(field),
                                                          poses_world_body, params, out, g);
  AEROBATCH_CUDA_CHECK_LAUNCH();
  AEROBATCH_CUDA_CHECK(cudaDeviceSynchronize());
}

}  // namespace aerobatch
