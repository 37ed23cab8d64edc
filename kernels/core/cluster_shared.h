// Distributed shared memory of a thread-block cluster (sm_90) by 32-bit shared::cluster addresses:
// one `mapa` per address, `ld.shared::cluster` loads and `st.async` stores, where
// cooperative_groups' map_shared_rank gives 64-bit generic pointers (two registers and 64-bit
// arithmetic per access).
#pragma once

#if defined(__CUDACC__)
#include <cstdint>

namespace aerobatch {

// The shared::cluster address of `p` (this block's shared memory) in block `rank` of the cluster.
__device__ __forceinline__ uint32_t cluster_shared_address(const void* p, int rank) {
  const uint32_t local = static_cast<uint32_t>(__cvta_generic_to_shared(p));
  uint32_t remote;
  asm("mapa.shared::cluster.u32 %0, %1, %2;" : "=r"(remote) : "r"(local), "r"(rank));
  return remote;
}

// 16 bytes at a 16-byte aligned shared::cluster address. Volatile, with a memory clobber: never
// moved across the cluster barriers that make the data visible.
__device__ __forceinline__ uint4 load_cluster_16(uint32_t address) {
  uint4 v;
  asm volatile("ld.shared::cluster.v4.u32 {%0, %1, %2, %3}, [%4];"
               : "=r"(v.x), "=r"(v.y), "=r"(v.z), "=r"(v.w)
               : "r"(address)
               : "memory");
  return v;
}

// 16 bytes to a 16-byte aligned shared::cluster address in another block, asynchronously: the
// store completes 16 bytes of the transaction count of the mbarrier at `barrier` (a
// shared::cluster address in the same block as `address`), which the receiving block waits on.
__device__ __forceinline__ void store_cluster_16_async(uint32_t address, uint4 v,
                                                       uint32_t barrier) {
  asm volatile(
      "st.async.shared::cluster.mbarrier::complete_tx::bytes.v4.b32 [%0], {%1, %2, %3, %4}, [%5];"
      :
      : "r"(address), "r"(v.x), "r"(v.y), "r"(v.z), "r"(v.w), "r"(barrier)
      : "memory");
}

// 4 bytes, likewise (a 4-byte aligned address).
__device__ __forceinline__ void store_cluster_4_async(uint32_t address, uint32_t v,
                                                      uint32_t barrier) {
  asm volatile("st.async.shared::cluster.mbarrier::complete_tx::bytes.b32 [%0], %1, [%2];"
               :
               : "r"(address), "r"(v), "r"(barrier)
               : "memory");
}

// `bytes` (a multiple of 16) from this block's shared memory at `from` (16-byte aligned) to the
// shared::cluster address `to` (16-byte aligned, another block's) by the bulk-copy engine,
// counted on the receiver's mbarrier at `barrier` like st.async. The source must have been made
// visible to the async proxy first (fence_proxy_async_shared) and must stay unchanged until the
// receiver has the bytes.
__device__ __forceinline__ void copy_cluster_bulk(uint32_t to, const void* from, uint32_t bytes,
                                                  uint32_t barrier) {
  asm volatile(
      "cp.async.bulk.shared::cluster.shared::cta.mbarrier::complete_tx::bytes [%0], [%1], %2, "
      "[%3];"
      :
      : "r"(to), "r"(static_cast<uint32_t>(__cvta_generic_to_shared(from))), "r"(bytes),
        "r"(barrier)
      : "memory");
}

// This thread's shared-memory stores made visible to the async proxy (bulk copies) that reads
// them after a barrier.
__device__ __forceinline__ void fence_proxy_async_shared() {
  asm volatile("fence.proxy.async.shared::cta;" ::: "memory");
}

}  // namespace aerobatch
#endif
