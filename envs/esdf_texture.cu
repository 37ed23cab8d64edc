// The texture atlas (envs/esdf_texture.h): env e is the tile (e % tiles_x, e / tiles_x) of one
// 3-D array of (tiles_x nx) x (tiles_y ny) x nz texels, so one texture object serves the batch.
// Tiles are laid out near-square: texel coordinates stay below a few thousand, where a float still
// resolves 1/1024 of a texel (finer than the filter's 1/256).
#include "envs/esdf_texture.h"

#include <cuda_fp16.h>
#include <cuda_runtime.h>

#include <cmath>
#include <string>

#include "envs/esdf_texture_field.cuh"
#include "host/buffer.h"
#include "host/cuda_check.h"
#include "host/error.h"
#include "host/memory.h"
#include "host/parallel_for.h"

namespace aerobatch {

namespace {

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

__global__ void fetch_kernel(TextureFieldOf field_of, const Vec3* points, const int32_t* env,
                             int64_t n, float* out) {
  const int64_t i = int64_t(blockIdx.x) * blockDim.x + threadIdx.x;
  if (i < n) out[i] = field_of(env[i])(points[i]);
}

}  // namespace

EsdfTexture::EsdfTexture(const EsdfBatchView& field, TexturePrecision precision)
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
    throw InputError(
        "--count", std::to_string(n),
        "at most " + std::to_string(max_tx * max_ty) + " envs of this grid in the texture atlas");
  int64_t tx = int64_t(std::ceil(std::sqrt(double(n))));
  tx = tx < max_tx ? tx : max_tx;
  int64_t ty = (n + tx - 1) / tx;
  tiles_x_ = int32_t(tx);
  tiles_y_ = int32_t(ty);
  const int64_t width = tx * s.nx, height = ty * s.ny, depth = s.nz;
  const int64_t texels = width * height * depth;
  const size_t elem = precision == TexturePrecision::kHalf ? 2 : 4;
  // the array and its staging copy live at once
  require_memory(Backend::kCuda, 2u * uint64_t(texels) * elem, "--count",
                 std::to_string(n) + " envs in the texture atlas");
  const cudaChannelFormatDesc desc = precision == TexturePrecision::kHalf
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

EsdfTexture::~EsdfTexture() {
  if (texture_) cudaDestroyTextureObject(cudaTextureObject_t(texture_));
  if (array_) cudaFreeArray(static_cast<cudaArray_t>(array_));
}

void EsdfTexture::fetch(const Vec3* points, const int32_t* env, int64_t n, float* out) const {
  if (n <= 0) return;
  fetch_kernel<<<unsigned((n + 255) / 256), 256>>>(texture_field_of(field_, view()), points, env, n,
                                                   out);
  AEROBATCH_CUDA_CHECK_LAUNCH();
  AEROBATCH_CUDA_CHECK(cudaDeviceSynchronize());
}

}  // namespace aerobatch
