// aerobatch worlds: generate a batch of seeded worlds of one family, build their signed ESDFs in
// one batched pass, write them as .npy with the metadata as JSON beside it.
#include <cstdio>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "envs/families/params.h"
#include "envs/maps/named_maps.h"
#include "envs/world_batch.h"
#include "envs/world_export.h"
#include "host/atomic_file.h"
#include "host/device_info.h"
#include "host/error.h"
#include "host/memory.h"
#include "tools/cli/args.h"
#include "tools/cli/batch_mpi.h"
#include "tools/cli/commands.h"
#include "tools/cli/world_args.h"

namespace aerobatch::cli {

namespace {

struct WorldsArgs {
  WorldArgs world;
  std::string map;  // a named map instead of a family (--map)
  std::string backend = "auto", out;
  bool quiet = false;
};

std::string params_help() {
  std::string text = "family parameters, NAME=VALUE (repeatable). Defaults:";
  for (Family f : {Family::kForest, Family::kWindow, Family::kBoxes, Family::kMaze}) {
    text += std::string("\n  ") + family_name(f) + ":";
    for (const ParamInfo& p : family_params(f)) {
      char buf[160];
      std::snprintf(buf, sizeof buf, " %s=%g", p.name.c_str(), double(p.default_value));
      text += buf;
    }
  }
  return text;
}

// --map NAME: the prototype's fixture map as one world (envs/maps/named_maps.h)
void run_named_map(const WorldsArgs& a) {
  const NamedMap m = parse_named_map(a.map, "--map");
  const Backend backend = parse_backend(a.backend);
  check_tensor_output(a.out);
  const MapWorld w = build_named_map(backend, m);
  export_named_map(w, a.out);
  if (!a.quiet)
    std::printf("built map %s (%d x %d x %d voxels at %g m) on %s; wrote %s and %s\n",
                named_map_name(m), w.spec.shape.nx, w.spec.shape.ny, w.spec.shape.nz,
                double(w.spec.resolution_m), backend_name(backend), a.out.c_str(),
                metadata_path_for(a.out).c_str());
}

void run_worlds(const WorldsArgs& a) {
  if (!a.map.empty()) return run_named_map(a);
  if (a.world.family.empty())
    throw InputError("--family", "nothing", "a family name (or --map NAME for a named map)");
  // validate everything before any expensive work
  const WorldSelection selection = parse_world_args(a.world);
  const WorldSpec& spec = selection.spec;
  const int64_t count = selection.count;
  const uint64_t first = selection.first;
  const Backend backend = parse_backend(a.backend);
  check_tensor_output(a.out);
  // the host copy of the ESDF for the .npy
  require_memory(Backend::kCpu, uint64_t(count) * uint64_t(spec.shape.voxels()) * 4u, "--count",
                 std::to_string(count));

  GenerateTiming t;
  const WorldBatch batch = WorldBatch::generate(backend, spec, first, count, &t);
  export_worlds(batch, a.out);

  if (!a.quiet) {
    const double voxels = double(count) * double(spec.shape.voxels());
    std::printf(
        "built %lld %s world%s (%d x %d x %d voxels at %g m, seed %llu, first %llu) on %s\n",
        static_cast<long long>(count), family_name(spec.family), count == 1 ? "" : "s",
        spec.shape.nx, spec.shape.ny, spec.shape.nz, double(spec.resolution_m),
        static_cast<unsigned long long>(spec.seed), static_cast<unsigned long long>(first),
        describe_backend_location(backend == Backend::kCuda).c_str());
    std::printf(
        "  occupancy %.3f ms (%.2f G voxels/s), signed EDT %.3f ms (%.2f G voxels/s), "
        "metadata %.3f ms (single run, includes first-call costs; bench/ has medians)\n",
        t.occupancy_ms, voxels / (t.occupancy_ms * 1e6), t.edt_ms, voxels / (t.edt_ms * 1e6),
        t.metadata_ms);
    const WorldInfo& w0 = batch.info().front();
    std::printf("  world %llu: start (%.2f, %.2f, %.2f) goal (%.2f, %.2f, %.2f), free %.1f m^3\n",
                static_cast<unsigned long long>(w0.index), double(w0.scenario.start_m.x),
                double(w0.scenario.start_m.y), double(w0.scenario.start_m.z),
                double(w0.scenario.goal_m.x), double(w0.scenario.goal_m.y),
                double(w0.scenario.goal_m.z), w0.free_volume_m3);
    std::printf("  wrote %s (%s float32) and %s\n", a.out.c_str(),
                format_bytes(uint64_t(voxels) * 4u).c_str(), metadata_path_for(a.out).c_str());
  }
}

// Under mpirun -np R (R > 1): rank r builds its range of the worlds, rank 0 writes the tensor in
// env order as the ranges arrive and the metadata of all of them: the single process's files.
void run_worlds_ranks(const WorldsArgs& a, const MpiRanks& ranks) {
  if (!a.map.empty()) {  // one world: rank 0's alone
    if (ranks.rank() == 0) run_named_map(a);
    return;
  }
  std::optional<WorldSelection> selection;
  Backend backend = Backend::kCpu;
  const auto parse = [&] {
    if (a.world.family.empty())
      throw InputError("--family", "nothing", "a family name (or --map NAME for a named map)");
    selection = parse_world_args(a.world);
    backend = parse_backend(a.backend);
  };
  const auto share_bytes = [&](EnvRange r) {
    return uint64_t(r.count) * uint64_t(selection->spec.shape.voxels()) * 4u;
  };
  const auto share_request = [&](EnvRange r) {
    return std::to_string(selection->count) + " (rank " + std::to_string(ranks.rank()) + ": " +
           describe_range(r, selection->count) + ")";
  };
  // rank 0 checks everything before any expensive work; the others learn the batch's size
  const std::optional<std::string> agreed = agree_on_inputs(ranks, [&] {
    parse();
    check_tensor_output(a.out);
    const EnvRange mine = env_range(selection->count, 0, ranks.size());
    require_memory(Backend::kCpu, share_bytes(mine), "--count", share_request(mine));
    return std::to_string(selection->count) + " " + std::to_string(selection->spec.shape.voxels());
  });
  if (!agreed) return;
  std::string parse_error;
  if (ranks.rank() != 0) try {
      parse();
    } catch (const std::exception& e) {
      parse_error = e.what();
    }
  const int64_t count = std::stoll(*agreed);
  const uint64_t voxels = std::stoull(agreed->substr(agreed->find(' ') + 1));

  GenerateTiming t;
  AtomicFileSet files;
  std::optional<NpyStream> npy;
  nlohmann::json doc;
  const std::vector<RankFailure> failures = run_shares(
      ranks, count, voxels,
      [&](EnvRange r) {
        if (!selection) throw std::runtime_error(parse_error);
        require_memory(Backend::kCpu, share_bytes(r), "--count", share_request(r));
        ShareResult res;
        if (r.count == 0) return res;
        const WorldSpec& spec = selection->spec;
        const WorldBatch batch =
            WorldBatch::generate(backend, spec, selection->first + uint64_t(r.first), r.count, &t);
        res.meta = world_metadata_json(batch);
        res.data = batch.esdf().to_host();
        return res;
      },
      [&](int rank, EnvRange, const std::string& meta) {
        if (meta.empty()) return;
        nlohmann::json part = nlohmann::json::parse(meta);
        if (rank == 0) {
          const GridShape s = selection->spec.shape;
          doc = std::move(part);
          doc["shape"][0] = count;
          npy.emplace(files.temp_path_for(a.out), NpyDtype::kFloat32,
                      std::vector<int64_t>{count, s.nz, s.ny, s.nx});
        } else {
          for (nlohmann::json& e : part["envs"]) doc["envs"].push_back(std::move(e));
        }
      },
      [&](int64_t, int64_t envs, const float* data) {
        npy->append(data, uint64_t(envs) * voxels * sizeof(float));
      });
  if (ranks.rank() != 0) return;
  if (!failures.empty()) throw_rank_failures(failures, count);
  npy->close();
  const std::string json_path = files.temp_path_for(metadata_path_for(a.out));
  write_text_file(json_path, doc.dump(1) + "\n");
  files.commit();

  if (!a.quiet) {
    const WorldSpec& spec = selection->spec;
    const double all = double(count) * double(voxels);
    std::printf(
        "built %lld %s world%s (%d x %d x %d voxels at %g m, seed %llu, first %llu) on %d MPI "
        "ranks, rank 0 on %s\n",
        static_cast<long long>(count), family_name(spec.family), count == 1 ? "" : "s",
        spec.shape.nx, spec.shape.ny, spec.shape.nz, double(spec.resolution_m),
        static_cast<unsigned long long>(spec.seed),
        static_cast<unsigned long long>(selection->first), ranks.size(),
        describe_backend_location(backend == Backend::kCuda).c_str());
    std::printf(
        "  rank 0's %s: occupancy %.3f ms, signed EDT %.3f ms, metadata %.3f ms (single run)\n",
        describe_range(env_range(count, 0, ranks.size()), count).c_str(), t.occupancy_ms, t.edt_ms,
        t.metadata_ms);
    std::printf("  wrote %s (%s float32) and %s\n", a.out.c_str(),
                format_bytes(uint64_t(all) * 4u).c_str(), metadata_path_for(a.out).c_str());
  }
}

}  // namespace

void add_worlds_command(CLI::App& app) {
  auto args = std::make_shared<WorldsArgs>();
  CLI::App* cmd = app.add_subcommand(
      "worlds", "generate seeded worlds of a family and their signed ESDFs (.npy + .json)");
  add_world_options(cmd, args->world, params_help());
  // --family or --map: one of the two
  CLI::Option* family = cmd->get_option("--family");
  family->required(false);
  cmd->add_option("--map", args->map,
                  "instead of --family: a named map, empty, forest_sparse, forest_dense or window "
                  "(the prototype's fixtures; one world)")
      ->excludes(family);
  cmd->add_option("--backend", args->backend, "auto, cpu or cuda (default auto)");
  cmd->add_option("--out", args->out, "output FILE.npy; FILE.json is written beside it")
      ->required();
  cmd->add_flag("--quiet", args->quiet, "print nothing on success");
  cmd->callback([args] {
    run_on_ranks([&](const MpiRanks& ranks) {
      if (ranks.size() > 1)
        run_worlds_ranks(*args, ranks);
      else
        run_worlds(*args);
    });
  });
}

}  // namespace aerobatch::cli
