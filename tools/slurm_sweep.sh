#!/usr/bin/env bash
# An example Slurm job for an `aerobatch sweep` spread over GPUs and machines on MPI: one rank per
# GPU, every rank planning a contiguous share of every cell, rank 0 writing the output folder
# (README "Scale-out on MPI"). Edit the #SBATCH lines and the sweep below for your cluster.
#
#   sbatch tools/slurm_sweep.sh                  # a fresh sweep into sweep-<job id>/
#   AEROBATCH_SWEEP_OUT=sweep-1234 sbatch tools/slurm_sweep.sh --resume   # complete one
#
# The build must have found the cluster's MPI (cmake -DAEROBATCH_MPI=ON fails loudly if not), and
# the output folder must be on a file system rank 0's node can write; other ranks need only the
# program. srun's --mpi plugin depends on how Slurm and the MPI were built: pmix is the common
# one, pmi2 the older; `mpirun` inside the allocation works too.
#SBATCH --job-name=aerobatch-sweep
#SBATCH --nodes=2
#SBATCH --ntasks-per-node=4
#SBATCH --gpus-per-node=4
#SBATCH --cpus-per-task=8
#SBATCH --time=00:30:00
set -euo pipefail

bin=${AEROBATCH_BIN:-build/aerobatch}
out=${AEROBATCH_SWEEP_OUT:-sweep-${SLURM_JOB_ID:-local}}
# CPU threads per rank for the host-side work (and for the CPU backend on nodes without GPUs)
export OMP_NUM_THREADS=${SLURM_CPUS_PER_TASK:-1}

# Each rank uses GPU (rank on its node) % (GPUs it sees): with --gpus-per-task=1 Slurm shows each
# rank one GPU, with --gpus-per-node the ranks of a node spread over its GPUs.
srun --mpi="${AEROBATCH_SRUN_MPI:-pmix}" "$bin" sweep \
  --maps empty,forest_sparse,forest_dense,window \
  --planners rrt,rrtstar,informed \
  --seeds 0:10000 --iters 4000 --backend auto \
  --out "$out" "$@"
