// The backends a test runs on: the CPU always; CUDA too when this build and machine have it.
#pragma once

#include <vector>

#include "host/backend.h"

namespace aerobatch::testing {

inline std::vector<Backend> backends_under_test() {
  std::vector<Backend> b{Backend::kCpu};
  if (cuda_available()) b.push_back(Backend::kCuda);
  return b;
}

}  // namespace aerobatch::testing
