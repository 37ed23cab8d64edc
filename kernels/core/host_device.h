// Marks functions callable from host and device code, so one body serves the CPU and CUDA backends.
#pragma once

#ifndef AEROBATCH_WITH_CUDA
#define AEROBATCH_WITH_CUDA 0
#endif

#if defined(__CUDACC__)
#define AB_HD __host__ __device__
#define AB_HD_INLINE __host__ __device__ __forceinline__
#define AB_UNROLL _Pragma("unroll")  // before a loop of constant trip count, in shared code
#else
#define AB_HD
#define AB_HD_INLINE inline
#define AB_UNROLL
#endif
