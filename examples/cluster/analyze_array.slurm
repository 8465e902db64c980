#!/bin/bash
# A study's trials analysed as a Slurm array job: task I of N analyses shard I/N of the inputs
# into shards/I; a second, dependent job merges the shards into what one run writes.
#
#   sbatch --array=1-16 examples/cluster/analyze_array.slurm /data/study
#   sbatch --dependency=afterany:<array job id> --wrap \
#     'kinanim merge shards/* --out results'
#
# Every task lists the same inputs in the same order (kinanim sorts each folder), so the shards
# partition them exactly; a task that finds bad files writes their error rows and exits 2.
#SBATCH --job-name=kinanim
#SBATCH --cpus-per-task=4
#SBATCH --mem=4G
#SBATCH --time=01:00:00
#SBATCH --output=logs/kinanim_%A_%a.out
set -euo pipefail
: "${SLURM_ARRAY_TASK_ID:?run with sbatch --array=1-N}"
N="${SLURM_ARRAY_TASK_COUNT:-${SLURM_ARRAY_TASK_MAX}}"
I="${SLURM_ARRAY_TASK_ID}"
export RAYON_NUM_THREADS="${SLURM_CPUS_PER_TASK:-1}"
mkdir -p shards
kinanim analyze "$@" --filter auto --shard "${I}/${N}" --out "shards/${I}"
