#!/usr/bin/env bash
# Builds the CUDA configuration here (any machine with nvcc, no GPU needed) and packs what a GPU
# machine needs to test and benchmark it without building: the chosen targets' executables, the
# CTest files that list their tests, the CUDA runtime library, and the absolute path the build was
# made at (the CTest files and the CLI tests name it; tools/device_run.sh makes that path lead to
# its own checkout). A GPU call then spends its time measuring, not compiling.
#
#   bash tools/device_pack.sh [TARGET...]    # default: the targets of tools/device_pending.sh
#   bash tools/device_pack.sh --all          # every program: the whole suite (25 MiB), for
#                                            # tools/device_run.sh with AEROBATCH_PREBUILT
#   AEROBATCH_BASELINE=DIR bash tools/device_pack.sh   # also DIR's bench_* programs (an earlier
#                                            # commit's build) as .devbin/baseline/, so that the
#                                            # baseline stage of tools/device_stages.sh times the
#                                            # commit before on the same card in the same call
#   # then, on the GPU machine, with .devbin carried:
#   AEROBATCH_PREBUILT=.devbin bash tools/device_pending.sh
#
# The pack is .devbin/ at the repository root (git-ignored); at most 56 MiB, since a call carries
# 64 MiB in all.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
command -v nvcc >/dev/null || { echo "device_pack: error: nvcc not found (PATH)" >&2; exit 1; }
prefix=()
[ -d .deps/root/usr ] && prefix=(-DCMAKE_PREFIX_PATH="$root/.deps/root/usr")
# -lineinfo: the device code's line table, so that Nsight Compute's source page (the sources stage
# of tools/device_stages.sh) counts instructions by CUDA source line; it changes no instruction
cmake -S . -B build-dev -DAEROBATCH_CUDA=ON -DCMAKE_BUILD_TYPE=Release -DCMAKE_CUDA_FLAGS=-lineinfo \
  "${prefix[@]}" >/dev/null
targets=("$@")
if [ "${targets[*]}" = "--all" ]; then
  read -ra targets <<<"$(cmake --build build-dev --target help | sed -n 's/^\.\.\. //p' |
    grep -E '^(test_|bench_|aerobatch_cli$)' | tr '\n' ' ')"
elif [ ${#targets[@]} -eq 0 ]; then
  read -ra targets <<<"$(AEROBATCH_PRINT_TARGETS=1 bash tools/device_pending.sh)"
fi
build_args=()
for t in "${targets[@]}"; do build_args+=(--target "$t"); done
cmake --build build-dev -j"$(nproc)" "${build_args[@]}"

# the executables of the targets, and every CTest file (they list the tests of all targets; ctest
# reports the ones not packed as not built, and tools/device_run.sh selects by name anyway)
list=$(mktemp)
trap 'rm -f "$list"' EXIT
for t in "${targets[@]}"; do
  case "$t" in
    aerobatch_cli) f=build-dev/aerobatch ;;
    test_*) f=build-dev/tests/$t ;;
    bench_*) f=build-dev/bench/$t ;;
    *) f=build-dev/$t ;;
  esac
  [ -x "$f" ] || { echo "device_pack: error: no executable $f for target $t" >&2; exit 1; }
  echo "$f" >>"$list"
done
find build-dev \( -name CTestTestfile.cmake -o -name "*_include.cmake" -o -name "*_tests.cmake" \) \
  -type f >>"$list"

rm -rf .devbin
mkdir -p .devbin/lib
tar -czf .devbin/build-dev.tar.gz -T "$list"
# the CUDA runtime the executables were linked with, under its soname
cudart=$(ldd "$(head -n 1 "$list")" | awk '/libcudart/ {print $1 " " $3}')
[ -n "$cudart" ] || { echo "device_pack: error: $(head -n 1 "$list") links no libcudart" >&2; exit 1; }
cp -L "${cudart#* }" ".devbin/lib/${cudart%% *}"
if [ -n "${AEROBATCH_BASELINE:-}" ]; then
  mkdir -p .devbin/baseline
  cp "$AEROBATCH_BASELINE"/bench_* .devbin/baseline/ ||
    { echo "device_pack: error: AEROBATCH_BASELINE=$AEROBATCH_BASELINE holds no bench_* program" >&2; exit 1; }
  [ -f "$AEROBATCH_BASELINE/COMMIT" ] && cp "$AEROBATCH_BASELINE/COMMIT" .devbin/baseline/COMMIT
fi
echo "$root" >.devbin/BUILD_ROOT
git rev-parse --short HEAD >.devbin/COMMIT
git diff --quiet HEAD || echo "dirty" >>.devbin/COMMIT
size=$(du -sm .devbin | cut -f1)
echo "device_pack: .devbin: ${#targets[@]} targets, ${size} MiB, built at $(cat .devbin/COMMIT | tr '\n' ' ')"
if [ "$size" -gt 56 ]; then
  echo "device_pack: error: .devbin is ${size} MiB, more than 56 MiB: pack fewer targets" >&2
  exit 1
fi
