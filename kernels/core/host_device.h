// Marks functions callable from host and device code, so one body serves the CPU and CUDA backends.
#pragma once

#ifndef AEROBATCH_WITH_CUDA
#define AEROBATCH_WITH_CUDA 0
#endif

#if defined(__CUDACC__)
#define AB_HD __host__ __device__
#define AB_HD_INLINE __host__ __device__ __forceinline__
#else
#define AB_HD
#define AB_HD_INLINE inline
#endif

// Before a loop of constant trip count in shared code: unrolled in the device pass (the host
// compilers do it themselves at -O3 and would warn of an unknown pragma).
#if defined(__CUDA_ARCH__)
#define AB_UNROLL _Pragma("unroll")
#else
#define AB_UNROLL
#endif
