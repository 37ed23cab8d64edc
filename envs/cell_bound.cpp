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
    const BatchVoxel at = field.shape.batch_voxel(v);
    code[v] = cell_bound_code_at(field.env(at.env), field.shape, at.i, at.j, at.k, quantum_m);
  }
};

}  // namespace

CellBounds::CellBounds(Backend backend, const EsdfBatchView& field, float quantum_voxels) {
  if (!(std::isfinite(quantum_voxels) && quantum_voxels > 0.0f && quantum_voxels <= 1.0f))
    throw InputError("bound_quantum_voxels", number_text(quantum_voxels), "(0, 1] voxels");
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
