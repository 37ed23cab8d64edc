#!/usr/bin/env bash
# The GPU call in stages, most wanted figure first, each under its own time limit and with its
# own logs ($OUT/STAGE/device_logs.tar.gz), so that a call cut short, or a machine taken back,
# still returns the stages that ran. Runs from a pack of tools/device_pack.sh (AEROBATCH_PREBUILT,
# default .devbin, carried); tools/device_run.sh does the work of each stage.
#
#   bash tools/device_stages.sh sweep tests           # 50 s on an H200 (2026-12-20)
#   bash tools/device_stages.sh esdf plan render      # 4 minutes
#   bash tools/device_stages.sh edt sweep             # about 90 s: an EDT change checked and timed
#   bash tools/device_stages.sh sanitize knear        # 4 minutes (racecheck cut at its limit)
#   bash tools/device_stages.sh profile               # up to 7 minutes
#   bash tools/device_stages.sh sources               # up to 5 minutes
#
# Stages: sweep (the CUDA sweep of issue 4 end to end, 120,000 runs, and their digest), tests (the
# GPU == CPU planner, edge-check, render and world tests), edt (the EDT's GPU tests and
# bench_esdf alone: a short call after an EDT change), baseline (an earlier commit's benches, packed with
# AEROBATCH_BASELINE: bench_esdf's default EDT rows, bench_render's and bench_plan's rows as the
# render and edges stages run them; the commit before, on the same card), edges (the edge-check tests and
# bench_plan's edge checks alone), plan (bench_plan: edge checks and the fused sweep variants),
# knear (bench_plan with the k-nearest set), render, esdf, sanitize (compute-sanitizer memcheck
# and racecheck on test_gpu_equivalence; racecheck runs past its limit there), sanitize_edt (both
# on GpuEquivalence.SignedEdtSmallBatchForSanitizers: the EDT's cluster forms, two worlds a
# shape), sanitize_render (both on the CUDA render and edge-check tests: the depth kernels of every
# field and the edge lanes against the CPU), sanitize_edges (both on the CUDA edge-check and probe
# tests alone), profile (Nsight Compute, --set full, on one launch each
# of the warp planner, the edge checker, the tiled depth kernel and the EDT's default plane-runs
# kernel: what bounds each), sources (the same on the EDT's and the depth kernel's launch alone, with each SASS
# instruction's execution count and stall samples, ncu_*_sass.csv, and each CUDA source line's,
# ncu_*_source.csv, from the pack's line table: which loop spends the instructions; on 2026-12-22
# the CUDA-line page came without counters, the SASS page with them), edt_sources (the same on
# the EDT's launch alone, about 60 s).
set -uo pipefail
cd "$(dirname "$0")/.."
[ $# -gt 0 ] || { echo "usage: device_stages.sh STAGE..." >&2; exit 2; }
stages="sweep tests edt baseline edges plan knear render esdf sanitize sanitize_edt sanitize_render sanitize_edges profile sources edt_sources"
for s in "$@"; do
  case " $stages " in *" $s "*) ;; *)
    echo "device_stages: error: unknown stage '$s' (allowed: $stages)" >&2
    exit 2 ;;
  esac
done
out=${OUT:-device-out}
export AEROBATCH_PREBUILT=${AEROBATCH_PREBUILT:-.devbin}
[ -f "$AEROBATCH_PREBUILT/build-dev.tar.gz" ] ||
  { echo "device_stages: error: no pack at $AEROBATCH_PREBUILT (run tools/device_pack.sh)" >&2; exit 1; }
# every stage starts from nothing but what it names
base=(AEROBATCH_SKIP_ESDF=1 AEROBATCH_ESDF_FAMILIES= AEROBATCH_SKIP_SANITIZER=1
  "AEROBATCH_CTEST_ARGS=-R ^NONE$" AEROBATCH_EXTRA_BENCHES= AEROBATCH_SWEEP_SEEDS=)
run_stage() {
  local name=$1 limit=$2
  shift 2
  echo "=== stage $name (limit ${limit}s, $(date +%T))"
  OUT=$out/$name timeout "$limit" env "${base[@]}" "$@" bash tools/device_run.sh
  echo "=== stage $name rc=$?"
}
# the launch-bound forms of the warp kernel (the brute-force scans, serial near checks and the
# memo lost by 4 to 28 % on an H200, e06003d: bench/RESULTS.md)
plan_args="--edges 100000000 --worlds 4096 --seeds 10000 --cpu-seeds 8 --gpu-sweep fused \
--kernels warp --scans grid --warp-blocks all --warp-queue both --edge-order grouped"
small_plan="--edges 4194304 --worlds 4096 --cpu-edges 4096 --reps 1 --seeds 1100 --cpu-seeds 1 \
--gpu-sweep fused --kernels warp --scans grid --edge-order grouped"
# the planner's profile on a small sweep (3,600 plans of 2000 iterations, about one wave): at
# 13,200 plans of 4000 its 36 kernel replays, each restoring the trees, ran past the time limit
plan_profile="--edges 32768 --worlds 64 --cpu-edges 1024 --reps 1 --seeds 300 --cpu-seeds 1 \
--iters 2000 --gpu-sweep fused --kernels warp --scans grid"
ncu_entries="bench_plan|$plan_profile|rrt_warp_kernel|1;bench_plan|$small_plan --no-sweep|edge_lanes_kernel|1;\
bench_render|--reps 1 --cpu-count 1 --w2-cpu-envs 0|depth_tiled_kernel|1;\
bench_esdf|--reps 1 --cpu-count 1|plane_runs_edt_kernel|1"
# bench_render's arguments in the render stage and the baseline's (AEROBATCH_RENDER_ARGS: for
# example fewer CPU envs, to leave the call's time to the GPU rows)
render_args=${AEROBATCH_RENDER_ARGS:---reps 10}
# bench_plan's edge checks alone (the edges stage, and the baseline's bench_plan)
edges_args="--edges 100000000 --worlds 4096 --cpu-edges 65536 --no-sweep --edge-order grouped"
# the cluster EDT's forms the edt stage times beside the default (bench_esdf --variants; each
# copies 2.5 GB back to be checked, so all 32 run past the stage's limit)
edt_variants=${AEROBATCH_EDT_VARIANTS:-staged_repeats,stored_pushes,deal_barrier,pull_columns}
for s in "$@"; do
  case "$s" in
    sweep) run_stage sweep 150 AEROBATCH_SWEEP_SEEDS=0:10000 "AEROBATCH_SWEEP_VARIANTS=--overlap on" ;;
    tests) run_stage tests 170 \
      "AEROBATCH_CTEST_ARGS=-R ^(PlanReproducibility|PlanEvents|NodeGrid|EdgeCheck|EdgeProbe|Render|RenderTrace|GpuEquivalence|Worlds|Families/WorldsPerFamily)\." ;;
    edt) run_stage edt 120 "AEROBATCH_CTEST_ARGS=-R ^GpuEquivalence\\." AEROBATCH_EXTRA_BENCHES=bench_esdf:60 \
      "AEROBATCH_ARGS_bench_esdf=--reps 5 --cpu-count 4 --phases --variants $edt_variants" ;;
    edges) run_stage edges 260 "AEROBATCH_CTEST_ARGS=-R ^(Edge(Check|Probe)|EsdfBricks)\\." AEROBATCH_EXTRA_BENCHES=bench_plan:230 \
      "AEROBATCH_ARGS_bench_plan=$edges_args" ;;
    plan) run_stage plan 210 AEROBATCH_EXTRA_BENCHES=bench_plan:200 "AEROBATCH_ARGS_bench_plan=$plan_args" ;;
    knear) run_stage knear 100 AEROBATCH_EXTRA_BENCHES=bench_plan:90 \
      "AEROBATCH_ARGS_bench_plan=--near-set k-nearest --kernels both --seeds 10000 --cpu-seeds 8 --gpu-sweep fused --edges 1048576" ;;
    render) run_stage render 120 "AEROBATCH_CTEST_ARGS=-R ^Render\\.Cuda" AEROBATCH_EXTRA_BENCHES=bench_render:110 \
      "AEROBATCH_ARGS_bench_render=$render_args" ;;
    esdf) run_stage esdf 60 AEROBATCH_EXTRA_BENCHES=bench_esdf:50 "AEROBATCH_ARGS_bench_esdf=--reps 5 --cpu-count 4" ;;
    baseline)  # the earlier commit's benches packed by AEROBATCH_BASELINE (tools/device_pack.sh):
      # bench_esdf's default EDT rows, bench_render's GPU rows (the render stage's arguments),
      # on this card beside the edt and render stages'
      mkdir -p "$out/baseline"
      ls "$AEROBATCH_PREBUILT"/baseline/bench_* >/dev/null 2>&1 || { echo "no baseline packed"; continue; }
      echo "=== stage baseline ($(cat "$AEROBATCH_PREBUILT/baseline/COMMIT" 2>/dev/null | head -n 1))"
      baseline_lib="$PWD/$AEROBATCH_PREBUILT/lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
      if [ -x "$AEROBATCH_PREBUILT/baseline/bench_esdf" ]; then
        LD_LIBRARY_PATH="$baseline_lib" timeout 30 \
          stdbuf -oL "$AEROBATCH_PREBUILT/baseline/bench_esdf" --reps 5 --cpu-count 4 --model-worlds 0 \
          --json "$out/baseline/bench_esdf.json" 2>&1 |
          grep -E "^(bench_esdf|stage|copy)|occupancy generation|fused cluster  |plane runs" |
          tee "$out/baseline/bench_esdf.txt"
      fi
      if [ -x "$AEROBATCH_PREBUILT/baseline/bench_render" ]; then
        LD_LIBRARY_PATH="$baseline_lib" timeout 110 \
          stdbuf -oL "$AEROBATCH_PREBUILT/baseline/bench_render" $render_args \
          --json "$out/baseline/bench_render.json" >"$out/baseline/bench_render.txt" 2>&1
        echo "baseline bench_render rc=$?"
        grep -E "gpu|copy bandwidth|bitwise" "$out/baseline/bench_render.txt"
      fi
      if [ -x "$AEROBATCH_PREBUILT/baseline/bench_plan" ]; then
        LD_LIBRARY_PATH="$baseline_lib" timeout 130 \
          stdbuf -oL "$AEROBATCH_PREBUILT/baseline/bench_plan" $edges_args \
          --json "$out/baseline/bench_plan.json" >"$out/baseline/bench_plan.txt" 2>&1
        echo "baseline bench_plan rc=$?"
        grep -iE "edges/s|edge checks|gpu" "$out/baseline/bench_plan.txt" | head -n 30
      fi ;;
    sanitize) run_stage sanitize 250 AEROBATCH_SKIP_SANITIZER= AEROBATCH_SANITIZE=test_gpu_equivalence ;;
    sanitize_edt) run_stage sanitize_edt 330 AEROBATCH_SKIP_SANITIZER= AEROBATCH_SANITIZE_TIMEOUT=160 \
      AEROBATCH_SANITIZE=test_gpu_equivalence:GpuEquivalence.SignedEdtSmallBatchForSanitizers ;;
    sanitize_render) run_stage sanitize_render 200 AEROBATCH_SKIP_SANITIZER= AEROBATCH_SANITIZE_TIMEOUT=90 \
      "AEROBATCH_SANITIZE=test_render:Render.Cuda* test_plan_edges:EdgeCheck.Cuda*" ;;
    sanitize_edges) run_stage sanitize_edges 200 AEROBATCH_SKIP_SANITIZER= AEROBATCH_SANITIZE_TIMEOUT=90 \
      "AEROBATCH_SANITIZE=test_plan_edges:EdgeCheck.Cuda* test_plan_edges_probe:EdgeProbe.Cuda* test_esdf_bricks:EsdfBricks.*" ;;
    profile) run_stage profile 420 AEROBATCH_NCU_TIMEOUT=100 "AEROBATCH_NCU=$ncu_entries" ;;
    sources) run_stage sources 300 AEROBATCH_NCU_TIMEOUT=140 AEROBATCH_NCU_SOURCE=1 \
      "AEROBATCH_NCU=bench_esdf|--reps 1 --cpu-count 1|plane_runs_edt_kernel|1;bench_render|--reps 1 --cpu-count 1 --w2-cpu-envs 0|depth_tiled_kernel|1" ;;
    edt_sources) run_stage edt_sources 150 AEROBATCH_NCU_TIMEOUT=140 AEROBATCH_NCU_SOURCE=1 \
      "AEROBATCH_NCU=bench_esdf|--reps 1 --cpu-count 1 --model-worlds 0|plane_runs_edt_kernel|1" ;;
  esac
done
