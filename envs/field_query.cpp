#include "envs/field_query.h"

#include "host/buffer.h"
#include "host/parallel_for.h"
#include "kernels/esdf/trilinear.h"

namespace aerobatch {

namespace {
struct QueryBody {
  EsdfBatchView field;
  const float* points_m;
  int64_t points_per_env;
  float* distance_m;
  float* gradient;
  AB_HD void operator()(int64_t q) const {
    const int64_t env = q / points_per_env;
    const Vec3 p = make_vec3(points_m[3 * q], points_m[3 * q + 1], points_m[3 * q + 2]);
    const DistanceSample s = sample_distance_gradient(field, env, p);
    distance_m[q] = s.distance_m;
    if (gradient) {
      gradient[3 * q] = s.gradient.x;
      gradient[3 * q + 1] = s.gradient.y;
      gradient[3 * q + 2] = s.gradient.z;
    }
  }
};
}  // namespace

void query_field(Backend backend, const EsdfBatchView& field, const float* points_m,
                 int64_t points_per_env, float* distance_m, float* gradient) {
  if (points_per_env <= 0) return;
  parallel_for(backend, field.n_envs * points_per_env,
               QueryBody{field, points_m, points_per_env, distance_m, gradient});
  detail::backend_synchronize(backend);
}

}  // namespace aerobatch
