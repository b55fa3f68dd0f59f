#!/usr/bin/env bash
# A talus study split across a Slurm job array, then merged into the files one run writes.
#
#   sbatch --array=1-8 examples/slurm/study_array.sh experiments/sobol.toml results/sobol
#   # when all 8 tasks are done (or chain it: sbatch --dependency=afterok:<job id> ...):
#   talus study merge results/sobol.shards/* --out results/sobol
#
# Each task computes its slice of the sample indices (shard K of N, K = SLURM_ARRAY_TASK_ID) into
# its own folder; a task that is killed or times out is rerun with the same command and
# --resume, and keeps what it finished. The merge checks that every shard ran the same study on
# the same inputs (their SHA-256 in each shard's manifest.json) and is complete.
#SBATCH --job-name=talus-study
#SBATCH --cpus-per-task=4
#SBATCH --time=02:00:00
set -euo pipefail
study=${1:?usage: sbatch --array=1-N study_array.sh STUDY.toml OUT}
out=${2:?usage: sbatch --array=1-N study_array.sh STUDY.toml OUT}
k=${SLURM_ARRAY_TASK_ID:?run this under sbatch --array}
n=${SLURM_ARRAY_TASK_COUNT:?run this under sbatch --array}
dir="$out.shards/$k"
resume=()
if [[ -f "$dir/manifest.json" ]]; then resume=(--resume); fi
talus study "$study" --shard "$k/$n" --threads "${SLURM_CPUS_PER_TASK:-1}" --out "$dir" "${resume[@]}"
