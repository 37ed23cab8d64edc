#include "envs/esdf_bricks.h"

#include <cstdint>
#include <string>

#include "host/error.h"
#include "host/memory.h"
#include "host/parallel_for.h"

namespace aerobatch {

namespace {

struct BrickBody {
  EsdfBatchView field;
  BrickLayout layout;
  float* bricks;

  AB_HD void operator()(int64_t v) const {
    const BatchVoxel at = field.shape.batch_voxel(v);
    bricks[at.env * layout.floats + layout.at(at.i, at.j, at.k)] = field.distance_m[v];
  }
};

}  // namespace

EsdfBricks::EsdfBricks(Backend backend, const EsdfBatchView& field)
    : layout_(brick_layout(field.shape)) {
  const GridShape s = field.shape;
  if (layout_.floats > int64_t(UINT32_MAX))
    throw InputError(
        "grid", std::to_string(s.nx) + " x " + std::to_string(s.ny) + " x " + std::to_string(s.nz),
        "fewer than 2^32 floats an env in bricks (x and y padded to 4, z to 2)");
  const std::string request = std::to_string(field.n_envs) + " envs";
  const uint64_t floats =
      checked_mul(uint64_t(field.n_envs), uint64_t(layout_.floats), "--count", request);
  require_memory(backend, checked_mul(floats, uint64_t(sizeof(float)), "--count", request),
                 "--count", request);
  bricks_ = Buffer<float>(backend, int64_t(floats));
  if (floats == 0) return;
  bricks_.fill_bytes(0);  // the padding: never read
  parallel_for(backend, field.n_envs * s.voxels(), BrickBody{field, layout_, bricks_.data()});
  detail::backend_synchronize(backend);
}

}  // namespace aerobatch
