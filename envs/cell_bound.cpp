#include "envs/cell_bound.h"

#include <cmath>
#include <string>

#include "host/error.h"
#include "host/memory.h"
#include "host/parallel_for.h"

namespace aerobatch {

namespace {

struct CellBoundBody {
  EsdfBatchView field;
  float quantum_m;
  uint8_t* code;

  AB_HD void operator()(int64_t v) const {
    const GridShape s = field.shape;
    const int64_t plane = int64_t(s.nx) * s.ny;
    const int64_t env = v / s.voxels();
    const int64_t in_env = v - env * s.voxels();
    const int32_t k = int32_t(in_env / plane);
    const int64_t rest = in_env - k * plane;
    const int32_t j = int32_t(rest / s.nx);
    const int32_t i = int32_t(rest - int64_t(j) * s.nx);
    code[v] = cell_bound_code_at(field.env(env), s, i, j, k, quantum_m);
  }
};

}  // namespace

CellBounds::CellBounds(Backend backend, const EsdfBatchView& field, float quantum_voxels) {
  if (!(std::isfinite(quantum_voxels) && quantum_voxels > 0.0f && quantum_voxels <= 1.0f))
    throw InputError("bound_quantum_voxels", std::to_string(quantum_voxels), "(0, 1] voxels");
  quantum_m_ = quantum_voxels * field.resolution_m;
  const int64_t n = field.n_envs * field.shape.voxels();
  const std::string request = std::to_string(field.n_envs) + " envs";
  require_memory(
      backend,
      checked_mul(uint64_t(field.n_envs), uint64_t(field.shape.voxels()), "--count", request),
      "--count", request);
  code_ = Buffer<uint8_t>(backend, n);
  if (n <= 0) return;
  parallel_for(backend, n, CellBoundBody{field, quantum_m_, code_.data()});
  detail::backend_synchronize(backend);
}

}  // namespace aerobatch
