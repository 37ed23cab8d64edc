// aerobatch esdf: the signed ESDF of occupancy grids read from .npy (one grid or a batch).
#include <cstdio>
#include <string>

#include "envs/esdf.h"
#include "host/atomic_file.h"
#include "host/buffer.h"
#include "host/device_info.h"
#include "host/error.h"
#include "host/memory.h"
#include "host/npy.h"
#include "host/timer.h"
#include "tools/cli/args.h"
#include "tools/cli/commands.h"

namespace aerobatch::cli {

namespace {

struct EsdfArgs {
  std::string occupancy, resolution, backend = "auto", out;
  bool quiet = false;
};

void run_esdf(const EsdfArgs& a) {
  const float resolution_m = parse_positive_float("--resolution", a.resolution);
  const Backend backend = parse_backend(a.backend);
  check_writable_output("--out", a.out);
  NpyArray occ = read_npy(a.occupancy, "--occupancy");
  if (occ.dtype != NpyDtype::kUint8 && occ.dtype != NpyDtype::kBool)
    throw InputError("--occupancy", quoted(a.occupancy) + " of dtype " + npy_dtype_name(occ.dtype),
                     "dtype uint8 or bool");
  const size_t rank = occ.shape.size();
  std::string shape_text = "(";
  for (size_t i = 0; i < rank; ++i) shape_text += (i ? ", " : "") + std::to_string(occ.shape[i]);
  shape_text += rank == 1 ? ",)" : ")";
  if (rank != 3 && rank != 4)
    throw InputError("--occupancy", quoted(a.occupancy) + " of shape " + shape_text,
                     "rank 3 (NZ, NY, NX) or rank 4 (N, NZ, NY, NX)");
  const int64_t n_envs = rank == 4 ? occ.shape[0] : 1;
  const int64_t nz = occ.shape[rank - 3], ny = occ.shape[rank - 2], nx = occ.shape[rank - 1];
  const auto edge_ok = [](int64_t n) { return n >= 1 && n <= kMaxGridEdge; };
  if (n_envs < 1 || !edge_ok(nx) || !edge_ok(ny) || !edge_ok(nz))
    throw InputError("--occupancy", quoted(a.occupancy) + " of shape " + shape_text,
                     "N >= 1 and 1.." + std::to_string(kMaxGridEdge) + " voxels per grid axis");
  const GridShape shape{int32_t(nx), int32_t(ny), int32_t(nz)};
  const uint64_t voxels = uint64_t(n_envs) * uint64_t(shape.voxels());
  require_memory(backend, checked_mul(voxels, 9u, "--occupancy", shape_text), "--occupancy",
                 quoted(a.occupancy) + " of shape " + shape_text);

  // bool and uint8 share the byte layout; nonzero is occupied either way
  Buffer<uint8_t> d_occ(backend, int64_t(voxels));
  d_occ.copy_from_host(occ.data.data(), int64_t(voxels));
  Buffer<float> d_esdf(backend, int64_t(voxels));
  Timer timer(backend);
  timer.start();
  signed_edt(backend, d_occ.data(), d_esdf.data(), n_envs, shape, resolution_m);
  const double edt_ms = timer.stop_ms();
  const std::vector<float> esdf = d_esdf.to_host();

  AtomicFileSet files;
  write_npy(files.temp_path_for(a.out), NpyDtype::kFloat32, occ.shape, esdf.data());
  files.commit();
  if (!a.quiet)
    std::printf("signed EDT of %lld grid%s of %lld x %lld x %lld on %s: %.3f ms; wrote %s\n",
                static_cast<long long>(n_envs), n_envs == 1 ? "" : "s", static_cast<long long>(nx),
                static_cast<long long>(ny), static_cast<long long>(nz),
                describe_backend_location(backend == Backend::kCuda).c_str(), edt_ms,
                a.out.c_str());
}

}  // namespace

void add_esdf_command(CLI::App& app) {
  auto args = std::make_shared<EsdfArgs>();
  CLI::App* cmd = app.add_subcommand(
      "esdf", "signed ESDF (metres, float32) of occupancy grids read from a .npy file");
  cmd->add_option("--occupancy", args->occupancy,
                  "uint8 or bool .npy, (NZ, NY, NX) or (N, NZ, NY, NX), nonzero = occupied, "
                  "voxel (0,0,0) centred at the origin")
      ->required();
  cmd->add_option("--resolution", args->resolution, "voxel side in metres")->required();
  cmd->add_option("--backend", args->backend, "auto, cpu or cuda (default auto)");
  cmd->add_option("--out", args->out, "output .npy, same shape as the occupancy")->required();
  cmd->add_flag("--quiet", args->quiet, "print nothing on success");
  cmd->callback([args] { run_esdf(*args); });
}

}  // namespace aerobatch::cli
