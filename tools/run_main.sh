#!/usr/bin/env bash
# Builds the aerobatch CLI (build/) and generates a batch of forest worlds with it:
#
#   bash tools/run_main.sh [extra aerobatch worlds options...]
#
# runs  build/aerobatch worlds --family forest --count N --seed 1 --out out/forest_N.npy
# with N from AEROBATCH_COUNT (default 4096 where a GPU is usable, else 256). AEROBATCH_CUDA
# (AUTO|ON|OFF, default AUTO) picks the backend build as in tools/run_tests.sh.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

bash tools/setup.sh

gpu_usable() { command -v nvidia-smi >/dev/null 2>&1 && nvidia-smi -L >/dev/null 2>&1; }

if gpu_usable; then default_count=4096; else default_count=256; fi
count=${AEROBATCH_COUNT:-$default_count}
case "$count" in
  '' | *[!0-9]*) echo "run_main: AEROBATCH_COUNT must be a positive integer, got '$count'" >&2; exit 1 ;;
esac
jobs=$(nproc 2>/dev/null || echo 2)

echo "run_main: configure build/ (AEROBATCH_CUDA=${AEROBATCH_CUDA:-AUTO})"
cmake -S . -B build -DAEROBATCH_CUDA="${AEROBATCH_CUDA:-AUTO}"
echo "run_main: build the CLI with -j$jobs"
cmake --build build -j"$jobs" --target aerobatch_cli

mkdir -p out
cmd=(build/aerobatch worlds --family forest --count "$count" --seed 1 --out "out/forest_$count.npy"
  "$@")
echo "run_main: ${cmd[*]}"
"${cmd[@]}"
