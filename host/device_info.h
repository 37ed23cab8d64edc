// Properties of the CUDA device in use, read off the device (never assumed).
#pragma once

#include <cstdint>
#include <string>

namespace aerobatch {

struct DeviceInfo {
  bool present = false;
  std::string name;  // "NVIDIA H100 80GB HBM3"
  int compute_major = 0, compute_minor = 0;
  int multiprocessors = 0;
  uint64_t global_memory_bytes = 0;
  uint64_t l2_bytes = 0;
  int max_shared_per_block_optin = 0;  // bytes a block may take after raising its limit
  int shared_per_multiprocessor = 0;
  int reserved_shared_per_block = 0;  // what the driver keeps of an SM's shared memory a block
};

DeviceInfo device_info();  // present == false without CUDA or without a device

// The host CPU's model name ("AMD EPYC ..."), from /proc/cpuinfo; "unknown" where there is none.
std::string cpu_model_name();

// A one-line description of where a backend runs ("cuda: NVIDIA H100 ..., 132 SMs" or "cpu: 2
// threads").
std::string describe_backend_location(bool cuda);

}  // namespace aerobatch
