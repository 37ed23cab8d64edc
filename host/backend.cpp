#include "host/backend.h"

#include "host/device_info.h"
#include "host/error.h"

namespace aerobatch {

bool cuda_available() { return device_info().present; }

Backend parse_backend(const std::string& name, const std::string& field) {
  if (name == "cpu") return Backend::kCpu;
  if (name == "auto") return cuda_available() ? Backend::kCuda : Backend::kCpu;
  if (name == "cuda") {
    if (!cuda_available()) {
      throw InputError(field, quoted(name),
                       AEROBATCH_WITH_CUDA ? "cpu or auto (no usable CUDA device found)"
                                           : "cpu or auto (this build has no CUDA backend)");
    }
    return Backend::kCuda;
  }
  throw InputError(field, quoted(name), "auto, cpu or cuda");
}

const char* backend_name(Backend b) { return b == Backend::kCuda ? "cuda" : "cpu"; }

}  // namespace aerobatch
