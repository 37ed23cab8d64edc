// Run-time backend choice. One binary holds both backends when built with CUDA; the choice is made
// once, near the top (the CLI's --backend), and passed down.
#pragma once

#include <string>

namespace aerobatch {

enum class Backend { kCpu, kCuda };

// True when this build has CUDA code and a usable device is present.
bool cuda_available();

// Parses "cpu", "cuda" or "auto" (CUDA where available, else CPU). Throws InputError naming `field`
// for any other value, or for "cuda" when no device is usable.
Backend parse_backend(const std::string& name, const std::string& field = "--backend");

const char* backend_name(Backend b);

}  // namespace aerobatch
