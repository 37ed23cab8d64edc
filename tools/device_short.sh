#!/usr/bin/env bash
# The short form of tools/device_pending.sh, for a session with little device time left (about
# 7 minutes on an H100): the GPU == CPU tests of the EDT, the edge checks and the renders, then
# bench_esdf (every cluster form and the pass prefixes), bench_plan's edge checks alone (refilling
# lanes against a thread per edge) and bench_render, without the planner sweep. Its targets are
# among tools/device_pack.sh's, so AEROBATCH_PREBUILT=.devbin works here too.
set -uo pipefail
export AEROBATCH_BUILD_TARGETS="bench_plan bench_render bench_esdf test_plan_edges test_plan_edges_texture test_plan_edges_probe test_esdf_bricks test_render \
test_render_trace test_gpu_equivalence test_worlds"
export AEROBATCH_SKIP_ESDF=1 AEROBATCH_ESDF_FAMILIES=""
export AEROBATCH_CTEST_ARGS="-R ^(EdgeCheck|EdgeProbe|EsdfBricks|Render|RenderTrace|GpuEquivalence|Worlds|Families/WorldsPerFamily)\."
export AEROBATCH_EXTRA_BENCHES="bench_esdf:45 bench_plan:60 bench_render:110"
export AEROBATCH_ARGS_bench_render="--reps 10"
export AEROBATCH_ARGS_bench_esdf="--reps 5 --cpu-count 4"
export AEROBATCH_ARGS_bench_plan="--no-sweep --edges 100000000 --worlds 4096 --cpu-edges 65536 \
--edge-order grouped --reps 5"
export AEROBATCH_SKIP_SANITIZER=1
exec timeout "${AEROBATCH_SHORT_TIMEOUT:-420}" bash "$(dirname "$0")/device_run.sh"
