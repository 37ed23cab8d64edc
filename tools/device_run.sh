#!/usr/bin/env bash
# One full pass on a GPU machine: configure and build the CUDA configuration, run the whole test
# suite (the gpu label checks GPU == CPU), the benchmarks, then compute-sanitizer on the GPU tests.
# Logs and JSON go to $OUT (or ./device-out). Header-only dependencies that machine lacks can be
# unpacked under .deps/root (see README "Developing"). AEROBATCH_PREBUILT=DIR takes the build
# from a pack of tools/device_pack.sh instead of configuring and building.
set -uo pipefail
# everything is logged to a scratch folder and packed into one archive under $OUT at the end
final_out=${OUT:-device-out}
out=$(mktemp -d)
mkdir -p "$final_out"
# packed after every stage too, so that a call cut off by its time limit still returns what ran
pack() { tar -czf "$final_out/device_logs.tar.gz" -C "$out" . 2>/dev/null; }
trap pack EXIT
prefix=""
[ -d .deps/root/usr ] && prefix="-DCMAKE_PREFIX_PATH=$PWD/.deps/root/usr"
stage() { pack; echo "== $* ($(date +%T))"; }

if [ -n "${AEROBATCH_PREBUILT:-}" ]; then
  # built elsewhere by tools/device_pack.sh: unpack, and make the path it was built at (which the
  # CTest files and the CLI tests name) lead to this checkout
  pack_dir=$AEROBATCH_PREBUILT
  stage "prebuilt ($(tr '\n' ' ' <"$pack_dir/COMMIT"))"
  rm -rf build-dev
  tar -xzf "$pack_dir/build-dev.tar.gz" || { echo "error: cannot unpack $pack_dir/build-dev.tar.gz"; exit 1; }
  built_at=$(cat "$pack_dir/BUILD_ROOT")
  if [ "$(cd "$built_at" 2>/dev/null && pwd -P)" != "$(pwd -P)" ]; then
    if [ -e "$built_at" ] || [ -L "$built_at" ]; then
      echo "error: the pack was built at $built_at, which exists here and is not this checkout"
      exit 1
    fi
    mkdir -p "$(dirname "$built_at")" && ln -s "$PWD" "$built_at" || exit 1
  fi
  case "$pack_dir" in /*) pack_lib=$pack_dir/lib ;; *) pack_lib=$PWD/$pack_dir/lib ;; esac
  export LD_LIBRARY_PATH="$pack_lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
else
  stage configure
  # AEROBATCH_CMAKE_ARGS: extra configure flags (e.g. -DCMAKE_CUDA_FLAGS=-lineinfo for ncu's source view)
  cmake -S . -B build-dev -DAEROBATCH_CUDA=ON -DCMAKE_BUILD_TYPE=Release $prefix ${AEROBATCH_CMAKE_ARGS:-} \
    >"$out/configure.log" 2>&1 || { tail -30 "$out/configure.log"; exit 1; }
  stage build
  # AEROBATCH_BUILD_TARGETS: only these targets (a short call), else everything
  targets=""
  for t in ${AEROBATCH_BUILD_TARGETS:-}; do targets="$targets --target $t"; done
  cmake --build build-dev -j"$(nproc)" $targets >"$out/build.log" 2>&1 || { grep -E "error" "$out/build.log" | head -30; exit 1; }
fi
nvidia-smi --query-gpu=name,driver_version,clocks.sm,clocks.max.sm --format=csv | tee "$out/gpu.txt"

stage tests
# 8 tests at a time with 2 OpenMP threads each: 8 x 16 threads on 16 cores made tests that step
# one vehicle thousands of times (an OpenMP region per step) time out
OMP_NUM_THREADS=2 ctest --test-dir build-dev -j8 --output-on-failure ${AEROBATCH_CTEST_ARGS:-} \
  >"$out/ctest.log" 2>&1
echo "ctest rc=$?"; tail -5 "$out/ctest.log"

stage bench
# the headline workload (4096 dense-forest worlds of 80x80x24), then other families for contrast
[ -z "${AEROBATCH_SKIP_ESDF:-}" ] &&
  stdbuf -oL build-dev/bench/bench_esdf --json "$out/bench_esdf.json" 2>&1 | tee "$out/bench_esdf.txt"
for fam in ${AEROBATCH_ESDF_FAMILIES-empty maze boxes}; do
  build-dev/bench/bench_esdf --family $fam --reps 10 --cpu-count 16 --json "$out/bench_esdf_$fam.json" \
    2>&1 | grep -E "gpu|==" | sed "s/^/$fam: /"
done
# entries are BENCH or BENCH:SECONDS (a time limit, so that one slow bench leaves time for the rest)
for entry in ${AEROBATCH_EXTRA_BENCHES:-}; do
  b=${entry%%:*}
  limit=300
  [ "$entry" != "${entry#*:}" ] && limit=${entry#*:}
  args_var="AEROBATCH_ARGS_$b"  # e.g. AEROBATCH_ARGS_bench_plan="--seeds 100"
  stage "$b ${!args_var:-} (limit ${limit}s)"
  # line-buffered, so that a bench cut off by its limit still leaves the rows it printed
  timeout "$limit" stdbuf -oL build-dev/bench/$b ${!args_var:-} --json "$out/$b.json" 2>&1 |
    tee "$out/$b.txt"
done

# The sweep of issue 4 end to end on the cuda backend (worlds, plans, every file written), and a
# digest of its runs (tools/runs_digest.py) to compare with a CPU sweep's: AEROBATCH_SWEEP_SEEDS
# is FIRST:END for `--seeds`. The runs themselves are too large to bring back; the digest is not.
# AEROBATCH_SWEEP_VARIANTS: extra flags per run, ';'-separated (one run each, e.g. "--overlap on;
# --overlap off"); one plain run without it.
if [ -n "${AEROBATCH_SWEEP_SEEDS:-}" ]; then
  IFS=';' read -ra sweep_variants <<<"${AEROBATCH_SWEEP_VARIANTS:- }"
  v=0
  for extra in "${sweep_variants[@]}"; do
    v=$((v + 1))
    stage "aerobatch sweep --seeds $AEROBATCH_SWEEP_SEEDS --backend cuda $extra"
    sweep_dir=$(mktemp -d)
    start_ns=$(date +%s%N)
    AEROBATCH_TIMELINE=1 build-dev/aerobatch sweep --maps empty,forest_sparse,forest_dense,window \
      --planners rrt,rrtstar,informed --seeds "$AEROBATCH_SWEEP_SEEDS" --iters 4000 \
      --backend cuda --quiet $extra --out "$sweep_dir" >"$out/sweep${v}_table.txt" 2>"$out/sweep${v}_err.txt"
    echo "sweep [$extra] rc=$? wall $(( ($(date +%s%N) - start_ns) / 1000000 )) ms" | tee "$out/sweep${v}_time.txt"
    cp "$sweep_dir/summary.json" "$out/sweep${v}_summary.json" 2>/dev/null
    python3 -c "import json,sys; s=json.load(open(sys.argv[1])); print('planning_ms_now', s.get('planning_ms_now'), 'host_ms_now', s.get('host_ms_now'))" \
      "$out/sweep${v}_summary.json" 2>&1 | tee -a "$out/sweep${v}_time.txt"
    grep '^timeline:' "$out/sweep${v}_err.txt" | tee -a "$out/sweep${v}_time.txt"
    python3 tools/runs_digest.py "$sweep_dir/runs.jsonl" | tee "$out/sweep${v}_digest.txt" | tail -1
    rm -rf "$sweep_dir"
  done
fi

# Nsight Compute: AEROBATCH_NCU="BENCH|ARGS|KERNEL_REGEX|LAUNCHES;..." profiles, per entry, that
# many launches of the kernels matching the regex in one run of the bench (--set full)
if [ -n "${AEROBATCH_NCU:-}" ] && command -v ncu >/dev/null; then
  IFS=';' read -ra ncu_entries <<<"$AEROBATCH_NCU"
  ni=0
  for entry in "${ncu_entries[@]}"; do
    ni=$((ni + 1))
    # BENCH and ARGS are the first two fields, LAUNCHES the last; the regex is all between, so
    # it may hold "|" itself (depth_(tiled|texture))
    nb=${entry%%|*}
    rest=${entry#*|}
    nargs=${rest%%|*}
    rest=${rest#*|}
    ncount=${rest##*|}
    nregex=${rest%|*}
    tag="${nb}_$ni"  # several entries may profile the same bench
    stage "ncu $nb /$nregex/"
    # AEROBATCH_NCU_SOURCE=1: also keep the report and its per-source-line counters (ncu_BENCH_N_source.csv)
    report=()
    [ -n "${AEROBATCH_NCU_SOURCE:-}" ] && report=(-o "$out/ncu_$tag" -f)
    timeout "${AEROBATCH_NCU_TIMEOUT:-240}" ncu --clock-control none --set full "${report[@]}" \
      -k "regex:${nregex:-.}" -c "${ncount:-3}" "build-dev/bench/$nb" $nargs \
      --json "$out/ncu_$tag.json" >"$out/ncu_$tag.txt" 2>&1
    echo "ncu rc=$?"
    if [ -n "${AEROBATCH_NCU_SOURCE:-}" ]; then
      ncu --import "$out/ncu_$tag.ncu-rep" --page details >>"$out/ncu_$tag.txt" 2>&1
      ncu --import "$out/ncu_$tag.ncu-rep" --page source --csv --print-source cuda \
        >"$out/ncu_${tag}_source.csv" 2>&1 || echo "source page: rc=$?"
      ncu --import "$out/ncu_$tag.ncu-rep" --page source --csv --print-source sass \
        >"$out/ncu_${tag}_sass.csv" 2>&1 || echo "sass page: rc=$?"
    fi
    grep -E "^  [a-z_]+.*\(|Duration|Memory Throughput|DRAM Throughput|L1/TEX Hit|L2 Hit|Achieved Occupancy|Registers Per|Compute \(SM\) Th|Warp Cycles Per Issued|Issue Slots Busy" \
      "$out/ncu_$tag.txt" | head -80
  done
fi

# a probe for an MPI launcher on this machine (several ranks sharing one GPU, issue 6)
command -v mpirun mpiexec >"$out/mpi_probe.txt" 2>&1
ls /usr/lib/x86_64-linux-gnu 2>/dev/null | grep -i -E "libmpi|openmpi|mpich" >>"$out/mpi_probe.txt" 2>&1
python3 -c "import mpi4py; print(mpi4py.get_config())" >>"$out/mpi_probe.txt" 2>&1
echo "mpi probe: $(tr '\n' ' ' <"$out/mpi_probe.txt" | cut -c1-300)"

# last: the sanitizers are slow, and a time limit should cut them rather than the figures
if [ -z "${AEROBATCH_SKIP_SANITIZER:-}" ] && command -v compute-sanitizer >/dev/null; then
  # entries are TEST or TEST:GTEST_FILTER
  for entry in ${AEROBATCH_SANITIZE:-test_gpu_equivalence test_edt}; do
    t=build-dev/tests/${entry%%:*}
    filter='*'
    [ "$entry" != "${entry#*:}" ] && filter=${entry#*:}
    [ -x "$t" ] || continue
    for tool in ${AEROBATCH_SANITIZE_TOOLS:-memcheck racecheck}; do
      stage "compute-sanitizer $tool $(basename "$t")"
      timeout "${AEROBATCH_SANITIZE_TIMEOUT:-120}" compute-sanitizer --tool $tool --error-exitcode 9 \
        "$t" --gtest_brief=1 --gtest_filter="$filter" \
        >"$out/sanitizer_${tool}_$(basename "$t").log" 2>&1
      echo "rc=$? $(grep -E 'ERROR SUMMARY|RACECHECK SUMMARY' "$out/sanitizer_${tool}_$(basename "$t").log" | tail -1)"
    done
  done
fi
