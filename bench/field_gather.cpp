#include "bench/field_gather.h"

#include "host/parallel_for.h"
#include "kernels/trace/esdf_field.h"

namespace aerobatch::bench {

namespace {

struct GatherBody {
  EsdfBatchView worlds;
  EdgeBatchView edges;
  const int32_t* counts;
  int32_t fixed_count;
  float* out;

  AB_HD void operator()(int64_t i) const {
    const EsdfEnvField<> field = esdf_env_field<>(worlds, edges.env[i]);
    const int32_t n = fixed_count > 0 ? fixed_count : counts[i];
    const Vec3 a = edges.a[i];
    const Vec3 d = edges.b[i] - a;
    const float step = n > 1 ? 1.0f / float(n - 1) : 0.0f;
    float sum = 0.0f;
    for (int32_t k = 0; k < n; ++k) sum += field(a + d * (float(k) * step));
    out[i] = sum;
  }
};

}  // namespace

void gather_field_along_edges(Backend backend, const EsdfBatchView& worlds,
                              const EdgeBatchView& edges, const int32_t* counts,
                              int32_t fixed_count, float* out) {
  parallel_for(backend, edges.count, GatherBody{worlds, edges, counts, fixed_count, out});
  detail::backend_synchronize(backend);
}

}  // namespace aerobatch::bench
