// Batched field queries: trilinear distance (and gradient) at points given per env.
#pragma once

#include <cstdint>

#include "host/backend.h"
#include "kernels/esdf/grid.h"

namespace aerobatch {

// points_m: (n_envs, points_per_env, 3) on the view's backend; distance_m: (n_envs,
// points_per_env); gradient: (n_envs, points_per_env, 3) or null. Point p of env e is sampled in
// env e's field.
void query_field(Backend backend, const EsdfBatchView& field, const float* points_m,
                 int64_t points_per_env, float* distance_m, float* gradient);

}  // namespace aerobatch
