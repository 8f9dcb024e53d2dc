#!/bin/bash
# Puts the shards together: records, summary.md, summary.csv and plots in $OUT. Lists missing
# shards and exits 2 when some are missing (re-run those array tasks, then this job again).
#SBATCH --job-name=rescue-sim-merge
#SBATCH --cpus-per-task=1
#SBATCH --mem=2G
#SBATCH --time=00:20:00
#SBATCH --output=logs/%x-%j.log
set -euo pipefail
: "${OUT:?set OUT to the output folder of the study}"
BIN=${RESCUE_SIM:-rescue-sim}
set +e
"$BIN" merge --out "$OUT" "$OUT"/shards/records-*-of-*.*
code=$?
set -e
if [ "$code" -eq 1 ]; then exit 0; fi
exit "$code"
