#!/usr/bin/env bash
# Data-parallel afrl training on a CPU cluster: one MPI process per node, every core of the node
# stepping that process's robots. Submit with `sbatch tools/slurm/afrl-train.sbatch`; resume a
# stopped job with the same node count: RESUME=runs/NAME/checkpoints/model_N.safetensors sbatch ...
#SBATCH --job-name=afrl-train
#SBATCH --nodes=8
#SBATCH --ntasks-per-node=1
#SBATCH --cpus-per-task=16
#SBATCH --time=04:00:00
#SBATCH --output=afrl-train-%j.log
set -euo pipefail
# The binary needs MPI: cargo build --release --features afrl-cli/mpi (on a login node).
AFRL=${AFRL:-target/release/afrl}
CONFIG=${CONFIG:-configs/af-rl/phase2-clearance.toml}
RUN=${RUN:-stairs-${SLURM_JOB_ID}}
# Total robots = 1024 per node; each process steps its share with its node's cores.
ROBOTS=$((1024 * SLURM_NNODES))
export RAYON_NUM_THREADS=$SLURM_CPUS_PER_TASK
if [ -n "${RESUME:-}" ]; then
  srun "$AFRL" train --resume "$RESUME" --set env.threads="$SLURM_CPUS_PER_TASK" --quiet
else
  srun "$AFRL" train --config "$CONFIG" --run-name "$RUN" --set train.num_robots=$ROBOTS \
    --set env.threads="$SLURM_CPUS_PER_TASK" --quiet
fi
