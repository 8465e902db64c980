#!/bin/bash
# A study's trials analysed as a Slurm array job: task I of N analyses shard I/N of the inputs
# into shards/I; a second, dependent job merges the shards into what one run writes.
#
#   sbatch --array=1-16 examples/cluster/analyze_array.slurm /data/study
#   sbatch --dependency=afterany:<array job id> --wrap \
#     'kinanim merge shards/* --out results'
#
# N is the array's size (KINANIM_SHARDS overrides it: re-running one task with --array=3 needs
# KINANIM_SHARDS=16); a 0-based array (--array=0-15) works too.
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
N="${KINANIM_SHARDS:-${SLURM_ARRAY_TASK_COUNT:?run with sbatch --array=1-N}}"
# A 0-based array (--array=0-15) shifts by one; otherwise the task ID is the shard.
if [ "${SLURM_ARRAY_TASK_MIN:-1}" = 0 ]; then I=$((SLURM_ARRAY_TASK_ID + 1)); else I="${SLURM_ARRAY_TASK_ID}"; fi
export RAYON_NUM_THREADS="${SLURM_CPUS_PER_TASK:-1}"
mkdir -p shards
kinanim analyze "$@" --filter auto --shard "${I}/${N}" --out "shards/${I}"
