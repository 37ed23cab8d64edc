#!/usr/bin/env bash
# Builds aerobatch (build/, Release, warnings as errors) and runs its tests.
#
#   bash tools/run_tests.sh
#
# AEROBATCH_CUDA=AUTO|ON|OFF (environment, default AUTO: CUDA where nvcc is found). Without a
# usable GPU (nvidia-smi absent or failing) the tests labelled `gpu` are left out.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

bash tools/setup.sh

gpu_usable() { command -v nvidia-smi >/dev/null 2>&1 && nvidia-smi -L >/dev/null 2>&1; }

jobs=$(nproc 2>/dev/null || echo 2)
cuda=${AEROBATCH_CUDA:-AUTO}

echo "run_tests: configure build/ (Release, AEROBATCH_WERROR=ON, AEROBATCH_CUDA=$cuda)"
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DAEROBATCH_WERROR=ON -DAEROBATCH_CUDA="$cuda" \
  -DAEROBATCH_BUILD_TESTS=ON
echo "run_tests: build with -j$jobs"
cmake --build build -j"$jobs"

if gpu_usable; then
  echo "run_tests: GPU usable: running all tests"
  ctest --test-dir build --output-on-failure -j"$jobs"
else
  echo "run_tests: no usable GPU: running the tests not labelled gpu"
  ctest --test-dir build --output-on-failure -j"$jobs" -LE gpu
fi
