#include "tools/cli/world_args.h"

#include "envs/families/params.h"
#include "envs/world_batch.h"
#include "host/error.h"
#include "tools/cli/args.h"

namespace aerobatch::cli {

void add_world_options(CLI::App* cmd, WorldArgs& args, const std::string& param_help) {
  cmd->add_option("--family", args.family, "empty, forest, window, boxes or maze")->required();
  cmd->add_option("--count", args.count, "number of worlds (default 1)");
  cmd->add_option("--seed", args.seed, "family seed, 64-bit (default 0)");
  cmd->add_option("--first", args.first, "index of the first world: worlds K..K+N-1 (default 0)");
  cmd->add_option("--dims", args.dims, "grid NX,NY,NZ in voxels (default 80,80,24)");
  cmd->add_option("--resolution", args.resolution, "voxel side in metres (default 0.5)");
  cmd->add_option("--param", args.params, param_help);
}

WorldSelection parse_world_args(const WorldArgs& a) {
  WorldSelection w;
  w.spec.family = parse_family(a.family);
  w.count = parse_int("--count", a.count, 1, int64_t(1) << 40);
  w.spec.seed = parse_uint64("--seed", a.seed);
  w.first = parse_uint64("--first", a.first);
  // worlds first .. first + count - 1: the last index must not wrap past 2^64 - 1
  if (w.first > UINT64_MAX - uint64_t(w.count - 1))
    throw InputError("--first", a.first + " with --count " + a.count,
                     "first + count - 1 <= 18446744073709551615");
  w.spec.shape = parse_dims("--dims", a.dims);
  w.spec.resolution_m = parse_positive_float("--resolution", a.resolution);
  for (const std::string& p : a.params) set_family_param(w.spec, p);
  validate_world_spec(w.spec);
  return w;
}

}  // namespace aerobatch::cli
