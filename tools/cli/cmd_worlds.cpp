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
#include "host/npy.h"
#include "tools/cli/args.h"
#include "tools/cli/batch_mpi.h"
#include "tools/cli/commands.h"
#include "tools/cli/partial_output.h"
#include "tools/cli/world_args.h"

namespace aerobatch::cli {

namespace {

struct WorldsArgs {
  WorldArgs world;
  std::string map;  // a named map instead of a family (--map)
  std::string backend = "auto", out;
  bool quiet = false, resume = false;
  std::string inputs;  // the options that decide the results (a partial output records them)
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

// Under mpirun -np R (R > 1), or with --resume: the worlds to build (all, or those the partial
// output lacks) in chunks over the ranks; rank 0 stores each chunk as it arrives
// (partial_output.h) and, once all are there, writes the single process's files.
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
  const auto chunk_bytes = [&](EnvRange r) {
    return uint64_t(r.count) * uint64_t(selection->spec.shape.voxels()) * 4u;
  };
  const auto chunk_request = [&](EnvRange r) {
    return std::to_string(selection->count) + " (rank " + std::to_string(ranks.rank()) + ": " +
           describe_range(r, selection->count) + ")";
  };
  // rank 0 checks everything and opens the partial output before any expensive work; the others
  // learn the batch's size and the envs to build
  std::optional<PartialOutput> partial;
  const std::optional<std::string> agreed = agree_on_inputs(ranks, [&] {
    parse();
    check_tensor_output(a.out);
    const GridShape s = selection->spec.shape;
    const int64_t n = selection->count;
    const uint64_t voxels = uint64_t(s.voxels());
    partial.emplace(a.out, "--out", npy_header(NpyDtype::kFloat32, {n, s.nz, s.ny, s.nx}), n,
                    voxels, a.inputs, a.resume);
    const std::vector<EnvRange> todo = partial->missing();
    const std::vector<EnvRange> first = chunk_plan(todo, ranks.size(), voxels)[0];
    if (!first.empty())
      require_memory(Backend::kCpu, chunk_bytes(first[0]), "--count", chunk_request(first[0]));
    return std::to_string(n) + " " + std::to_string(voxels) + "\n" + encode_ranges(todo);
  });
  if (!agreed) return;
  std::string parse_error;
  if (ranks.rank() != 0) try {
      parse();
    } catch (const std::exception& e) {
      parse_error = e.what();
    }
  const size_t nl = agreed->find('\n');
  const int64_t count = std::stoll(*agreed);
  const uint64_t voxels = std::stoull(agreed->substr(agreed->find(' ') + 1, nl));
  const std::vector<EnvRange> todo = decode_ranges(agreed->substr(nl + 1));

  GenerateTiming t;  // rank 0's chunks, summed
  int64_t built_now = 0;
  const std::vector<RankFailure> failures = run_chunks(
      ranks, todo, voxels,
      [&](EnvRange r) {
        if (!selection) throw std::runtime_error(parse_error);
        require_memory(Backend::kCpu, chunk_bytes(r), "--count", chunk_request(r));
        GenerateTiming chunk;
        const WorldBatch batch = WorldBatch::generate(
            backend, selection->spec, selection->first + uint64_t(r.first), r.count, &chunk);
        t.occupancy_ms += chunk.occupancy_ms;
        t.edt_ms += chunk.edt_ms;
        t.metadata_ms += chunk.metadata_ms;
        ShareResult res;
        res.meta = world_metadata_json(batch);
        res.data = batch.esdf().to_host();
        return res;
      },
      [&](EnvRange r, const ShareResult& res) {
        partial->store(r, res.meta, res.data.data());
        built_now += r.count;
      });
  if (ranks.rank() != 0) return;
  if (!failures.empty())
    throw_rank_failures(failures, count, partial->stored_envs(), partial->data_path());

  // every chunk is stored: the metadata of all in env order beside the tensor moved into place
  nlohmann::json doc;
  for (const PartialOutput::Stored& s : partial->stored()) {
    nlohmann::json part = nlohmann::json::parse(s.meta);
    if (s.range.first == 0) {
      doc = std::move(part);
      doc["shape"][0] = count;
    } else {
      for (nlohmann::json& e : part["envs"]) doc["envs"].push_back(std::move(e));
    }
  }
  partial->close_data();
  AtomicFileSet files;
  write_text_file(files.temp_path_for(metadata_path_for(a.out)), doc.dump(1) + "\n");
  files.adopt(partial->data_path(), a.out);
  files.commit();
  partial->remove();

  if (!a.quiet) {
    const WorldSpec& spec = selection->spec;
    const double all = double(count) * double(voxels);
    std::printf(
        "built %lld %s world%s (%d x %d x %d voxels at %g m, seed %llu, first %llu) on %d "
        "rank%s, rank 0 on %s; %lld built now%s\n",
        static_cast<long long>(count), family_name(spec.family), count == 1 ? "" : "s",
        spec.shape.nx, spec.shape.ny, spec.shape.nz, double(spec.resolution_m),
        static_cast<unsigned long long>(spec.seed),
        static_cast<unsigned long long>(selection->first), ranks.size(),
        ranks.size() == 1 ? "" : "s", describe_backend_location(backend == Backend::kCuda).c_str(),
        static_cast<long long>(built_now), built_now < count ? " (the rest resumed)" : "");
    std::printf(
        "  rank 0's chunks: occupancy %.3f ms, signed EDT %.3f ms, metadata %.3f ms (single run)\n",
        t.occupancy_ms, t.edt_ms, t.metadata_ms);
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
  cmd->add_flag("--resume", args->resume,
                "complete the partial output (FILE.npy.partial) that a failed MPI rank left, "
                "computing only the worlds it lacks");
  cmd->callback([args, cmd] {
    args->inputs = options_text(*cmd, {"--backend", "--out", "--quiet", "--resume"});
    run_on_ranks([&](const MpiRanks& ranks) {
      if (ranks.size() > 1 || args->resume)
        run_worlds_ranks(*args, ranks);
      else
        run_worlds(*args);
    });
  });
}

}  // namespace aerobatch::cli
