#include "envs/corner_quads.h"

#include <string>

#include "host/error.h"
#include "host/memory.h"
#include "host/parallel_for.h"

namespace aerobatch {

namespace {

struct CornerQuadBody {
  EsdfBatchView field;
  CornerQuad* quads;

  AB_HD void operator()(int64_t v) const {
    const BatchVoxel at = field.shape.batch_voxel(v);
    quads[v] = corner_quad_at(field.env(at.env), field.shape, at.i, at.j, at.k);
  }
};

}  // namespace

CornerQuads::CornerQuads(Backend backend, const EsdfBatchView& field) {
  const int64_t n = field.n_envs * field.shape.voxels();
  const std::string request = std::to_string(field.n_envs) + " envs";
  const uint64_t voxels =
      checked_mul(uint64_t(field.n_envs), uint64_t(field.shape.voxels()), "--count", request);
  require_memory(backend, checked_mul(voxels, uint64_t(sizeof(CornerQuad)), "--count", request),
                 "--count", request);
  quads_ = Buffer<CornerQuad>(backend, n);
  if (n <= 0) return;
  parallel_for(backend, n, CornerQuadBody{field, quads_.data()});
  detail::backend_synchronize(backend);
}

}  // namespace aerobatch
