#!/usr/bin/env bash
# The GPU call that measures what has not yet run on a GPU (bench/RESULTS.md marks each such
# figure "not yet run on a GPU"): the edge checker's refilling lanes against a thread per edge,
# the render's memo, bounded and solved marches against the exact one, the EDT split by pass and
# pass 2 on tiles, the planner sweep with the node grid, near-check chunks, the edge memo and
# both launch bounds, the sweep end to end, and the GPU == CPU tests of all of it. About 9
# minutes on an H100; `tools/device_run.sh` does the work, this only chooses its stages. Run it at the repository
# root of the GPU machine (with .deps/root carried where that machine has no network), or with
# AEROBATCH_PREBUILT=.devbin after tools/device_pack.sh here (.devbin carried: no build there).
set -uo pipefail
export AEROBATCH_BUILD_TARGETS="aerobatch_cli bench_plan bench_render bench_esdf test_plan \
test_plan_grid test_plan_events test_plan_edges test_plan_edges_texture test_plan_edges_probe test_esdf_bricks test_render test_render_fast test_render_trace \
test_render_cli test_gpu_equivalence test_worlds"
export AEROBATCH_SKIP_ESDF=1 AEROBATCH_ESDF_FAMILIES=""
export AEROBATCH_CTEST_ARGS="-R ^(PlanReproducibility|PlanEvents|NodeGrid|EdgeCheck|EdgeProbe|EsdfBricks|Render|RenderTrace|RenderCli|GpuEquivalence|Worlds|Families/WorldsPerFamily)\."
export AEROBATCH_EXTRA_BENCHES="bench_plan:170 bench_render:110 bench_esdf:45"
export AEROBATCH_ARGS_bench_render="--reps 10"
export AEROBATCH_ARGS_bench_esdf="--reps 5 --cpu-count 4"
export AEROBATCH_ARGS_bench_plan="--edges 100000000 --worlds 4096 --seeds 10000 --cpu-seeds 8 \
--gpu-sweep fused --kernels warp --scans both --warp-blocks all --near-checks both --plan-memo \
--edge-order grouped"
export AEROBATCH_SWEEP_SEEDS=0:10000 AEROBATCH_SWEEP_VARIANTS="--overlap on"
export AEROBATCH_SKIP_SANITIZER=1
# tools/device_pack.sh builds these targets elsewhere when asked for them this way
[ -n "${AEROBATCH_PRINT_TARGETS:-}" ] && { echo "$AEROBATCH_BUILD_TARGETS"; exit 0; }
exec timeout "${AEROBATCH_PENDING_TIMEOUT:-580}" bash "$(dirname "$0")/device_run.sh"
