#!/usr/bin/env bash
# Scaling across GPUs (issue 7): the 120,000-plan sweep and the W1 render (4096 dense-forest envs,
# one 64 x 48 camera, 90 deg, 20 m) on R ranks under mpirun, one rank per GPU (rank r takes GPU
# r % count: README "Scale-out on MPI"). Each run's outputs are compared with the one-rank run's,
# bit for bit: the sweep's runs by tools/runs_digest.py (which leaves out plan_ms), the render's
# .npy and .json with cmp. Each run is timed whole (process start to exit, mpirun included: what a
# user waits for), and the table gives the median of AEROBATCH_REPS runs and the speed-up over
# one rank; and the phase that scales as the program reports it: the sweep's planning ("runs
# planned now in", rank 0's) and W1's render (the slowest rank's chunks together). Ranks beyond the GPUs seen share them: on a one-GPU machine R = 2 checks the path
# (every byte of the outputs), not the scaling.
#
#   bash tools/scaling.sh                          # R = 1, 2, 4, 8 up to the GPUs seen (1 and 2
#                                                  # where one is seen), both workloads
#   AEROBATCH_RANKS="1 2 4" bash tools/scaling.sh  # chosen counts
#   AEROBATCH_SCALING=w1 AEROBATCH_SCALING_SEEDS=0:1000 bash tools/scaling.sh   # shorter
#
# Env: AEROBATCH_BIN (default build-dev/aerobatch, else build/aerobatch), OUT (default
# scaling-out: the table scaling.md, each run's logs in scaling_logs.tar.gz), AEROBATCH_REPS
# (3), AEROBATCH_BACKEND (cuda), AEROBATCH_SCALING (sweep,w1), AEROBATCH_SCALING_SEEDS
# (0:10000), AEROBATCH_SWEEP_FLAGS (--overlap on: the sweep stage's form), AEROBATCH_W1_ENVS
# (4096).
set -uo pipefail
cd "$(dirname "$0")/.." || exit 1
bin=${AEROBATCH_BIN:-}
if [ -z "$bin" ]; then
  bin=build-dev/aerobatch
  [ -x "$bin" ] || bin=build/aerobatch
fi
[ -x "$bin" ] || { echo "scaling: error: no program at $bin (AEROBATCH_BIN)" >&2; exit 1; }
command -v mpirun >/dev/null || { echo "scaling: error: mpirun not found (PATH)" >&2; exit 1; }
out=${OUT:-scaling-out}
reps=${AEROBATCH_REPS:-3}
backend=${AEROBATCH_BACKEND:-cuda}
seeds=${AEROBATCH_SCALING_SEEDS:-0:10000}
workloads=${AEROBATCH_SCALING:-sweep,w1}
sweep_flags=${AEROBATCH_SWEEP_FLAGS:---overlap on}
w1_envs=${AEROBATCH_W1_ENVS:-4096}
for v in "AEROBATCH_REPS=$reps" "AEROBATCH_W1_ENVS=$w1_envs"; do
  case "${v#*=}" in '' | *[!0-9]* | 0)
    echo "scaling: error: ${v%%=*}='${v#*=}' (allowed: a whole number >= 1)" >&2; exit 2 ;;
  esac
done
for w in ${workloads//,/ }; do
  case "$w" in sweep | w1) ;; *)
    echo "scaling: error: AEROBATCH_SCALING has '$w' (allowed: sweep, w1, comma-separated)" >&2
    exit 2 ;;
  esac
done
gpus=0
if command -v nvidia-smi >/dev/null; then gpus=$(nvidia-smi -L 2>/dev/null | grep -c '^GPU'); fi
if [ -n "${AEROBATCH_RANKS:-}" ]; then
  ranks=$AEROBATCH_RANKS
else
  ranks=1
  for r in 2 4 8; do [ "$r" -le "$gpus" ] && ranks="$ranks $r"; done
  [ "$gpus" -le 1 ] && ranks="1 2"
fi
for r in $ranks; do
  case "$r" in '' | *[!0-9]* | 0)
    echo "scaling: error: AEROBATCH_RANKS has '$r' (allowed: whole numbers >= 1)" >&2; exit 2 ;;
  esac
done
mkdir -p "$out"
rm -f "$out"/*-phase.txt
cores=$(nproc)
mpi_flags=(--bind-to none)
[ "$(id -u)" = 0 ] && mpi_flags+=(--allow-run-as-root)

# runs one workload on R ranks into DIR; prints the wall time in seconds
run_once() {
  local w=$1 r=$2 dir=$3 threads=$((cores / $2 > 0 ? cores / $2 : 1))
  rm -rf "$dir" && mkdir -p "$dir"
  local cmd
  if [ "$w" = sweep ]; then
    # shellcheck disable=SC2206,SC2054  # $sweep_flags splits into words; the commas are values
    cmd=("$bin" sweep --maps empty,forest_sparse,forest_dense,window --planners rrt,rrtstar,informed
      --seeds "$seeds" --iters 4000 --backend "$backend" $sweep_flags --out "$dir/sweep")
  else
    cmd=("$bin" render --family forest --count "$w1_envs" --width 64 --height 48 --hfov 90
      --max-range 20 --backend "$backend" --out "$dir/w1.npy")
  fi
  local start end
  start=$(date +%s%N)
  # the timeline (stderr.txt) says where each run's time went, rank by rank
  OMP_NUM_THREADS=$threads AEROBATCH_TIMELINE=1 mpirun -np "$r" --oversubscribe "${mpi_flags[@]}" \
    -x OMP_NUM_THREADS -x AEROBATCH_TIMELINE "${cmd[@]}" >"$dir/stdout.txt" 2>"$dir/stderr.txt"
  local rc=$?
  end=$(date +%s%N)
  [ $rc -eq 0 ] || { echo "scaling: error: $w on $r ranks exited $rc ($dir/stderr.txt)" >&2; return 1; }
  awk -v ns=$((end - start)) 'BEGIN { printf "%.3f\n", ns / 1e9 }'
}

# what must be the same bits whatever the rank count
fingerprint() {
  local w=$1 dir=$2
  if [ "$w" = sweep ]; then
    python3 tools/runs_digest.py "$dir/sweep/runs.jsonl" | tail -1
  else
    sha256sum "$dir/w1.npy" "$dir/w1.json" | awk '{ printf "%s ", $1 } END { print "" }'
  fi
}

median() { sort -g | awk '{ v[NR] = $1 } END { print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2 }'; }

status=0
{
  echo "| workload | ranks | GPUs seen | median s, whole | min s | speed-up | planning / render ms (speed-up) | outputs as 1 rank's |"
  echo "| --- | --- | --- | --- | --- | --- | --- | --- |"
} >"$out/scaling.md"
for w in ${workloads//,/ }; do
  base_median="" base_print="" base_phase=""
  for r in $ranks; do
    times=() row_same=yes
    for ((k = 0; k < reps; ++k)); do
      dir="$out/$w-r$r-$k"
      t=$(run_once "$w" "$r" "$dir") || { status=1; continue 2; }
      times+=("$t")
      p=$(fingerprint "$w" "$dir") || { echo "scaling: error: no outputs to compare in $dir" >&2; status=1; continue 2; }
      if [ "$w" = sweep ]; then
        sed -n 's/.* runs planned now in \([0-9.]*\) ms.*/\1/p' "$dir/stdout.txt"
      else
        sed -n 's/^  render \([0-9.]*\) ms.*/\1/p' "$dir/stdout.txt"
      fi >>"$out/$w-r$r-phase.txt"
      echo "$p" >"$dir/fingerprint.txt"
      [ -z "$base_print" ] && base_print=$p
      same=yes
      [ "$p" = "$base_print" ] || { same=NO row_same=NO status=1; }
      # keep the logs, not the outputs (W1 is 50 MB, the sweep's runs 200 MB)
      rm -rf "$dir/sweep" "$dir/w1.npy" "$dir/w1.json"
      echo "scaling: $w on $r ranks, run $((k + 1)) of $reps: $t s, outputs as 1 rank's: $same" >&2
    done
    med=$(printf '%s\n' "${times[@]}" | median)
    min=$(printf '%s\n' "${times[@]}" | sort -g | head -1)
    [ -z "$base_median" ] && base_median=$med
    speed=$(awk -v a="$base_median" -v b="$med" 'BEGIN { printf "%.2fx", a / b }')
    phase=$(median <"$out/$w-r$r-phase.txt")
    [ -z "$base_phase" ] && base_phase=$phase
    phase="$phase ($(awk -v a="$base_phase" -v b="$phase" 'BEGIN { printf "%.2fx", a / b }'))"
    echo "| $w | $r | $gpus | $med | $min | $speed | $phase | $row_same |" >>"$out/scaling.md"
  done
done
# each run's logs in one file (a GPU call returns a few files, not a folder per run)
(cd "$out" && tar -czf scaling_logs.tar.gz --remove-files -- */ 2>/dev/null)
cat "$out/scaling.md"
exit $status
