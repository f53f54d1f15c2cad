#!/usr/bin/env bash
# One share of a sharded qfi report or map, as a task of a Slurm array job: runs
#   $QFI ARGS… --shard $SLURM_ARRAY_TASK_ID/$QFI_SHARDS --out $QFI_OUT/part-$SLURM_ARRAY_TASK_ID.json
# submit.sh sets QFI (the binary), QFI_OUT (the output directory) and QFI_SHARDS (N).
#SBATCH --job-name=qfi-shard
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=1
set -euo pipefail
: "${QFI:=qfi}"
: "${QFI_OUT:?QFI_OUT: the output directory (set by submit.sh)}"
: "${QFI_SHARDS:?QFI_SHARDS: the number of shares (set by submit.sh)}"
k="${SLURM_ARRAY_TASK_ID:?not run as a Slurm array task}"
# One thread per task: Slurm gives each task its CPU; the array is the parallelism.
export RAYON_NUM_THREADS="${SLURM_CPUS_PER_TASK:-1}"
exec "$QFI" "$@" --shard "$k/$QFI_SHARDS" --out "$QFI_OUT/part-$k.json"
