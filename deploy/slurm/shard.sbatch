#!/bin/bash
# One shard of a study per array task. Submit with deploy/slurm/submit.sh (which passes SHARDS,
# STUDY and OUT and chains the merge), or by hand:
#   sbatch --array=0-15 --export=ALL,SHARDS=16,STUDY=studies/noise.toml,OUT=$PWD/out/noise \
#       deploy/slurm/shard.sbatch
#SBATCH --job-name=rescue-sim-shard
#SBATCH --cpus-per-task=2
#SBATCH --mem=2G
#SBATCH --time=01:00:00
#SBATCH --output=logs/%x-%A_%a.log
set -euo pipefail
: "${SHARDS:?set SHARDS to the number of array tasks}"
: "${STUDY:?set STUDY to the study file}"
: "${OUT:?set OUT to a folder every node can write}"
BIN=${RESCUE_SIM:-rescue-sim}
mkdir -p "$OUT/shards"
# Plans are solved once per scenario variant in each task; for a study that sweeps [sim] keys
# only, pass PLANS=FILE (made once with `rescue-sim plan SCENARIO --save-plans FILE`).
extra=()
if [ -n "${PLANS:-}" ]; then extra+=(--plans "$PLANS"); fi
# Exit code 1 means "the shard ran, some missions failed or touched": a result, not a crash.
# Only 2 (bad input, unwritable output) fails the task.
set +e
"$BIN" sweep "$STUDY" --out "$OUT/shards" --shard "$SLURM_ARRAY_TASK_ID/$SHARDS" \
    --jobs "${SLURM_CPUS_PER_TASK:-1}" "${extra[@]}"
code=$?
set -e
if [ "$code" -eq 1 ]; then exit 0; fi
exit "$code"
