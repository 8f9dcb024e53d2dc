#!/bin/bash
# Submits a study as a job array of SHARDS tasks and a merge job that runs after all of them.
#   bash deploy/slurm/submit.sh studies/noise.toml out/noise 16
set -euo pipefail
STUDY=${1:?usage: submit.sh STUDY.toml OUT_DIR SHARDS}
OUT=$(realpath -m "${2:?usage: submit.sh STUDY.toml OUT_DIR SHARDS}")
SHARDS=${3:?usage: submit.sh STUDY.toml OUT_DIR SHARDS}
mkdir -p logs "$OUT"
# Check the study (every point is validated) before queueing anything: a bad key exits 2 here.
rescue-sim sweep "$STUDY" --out "$OUT/check" --shard "0/$((SHARDS * 1000000))" >/dev/null
rm -rf "$OUT/check"
jid=$(sbatch --parsable --array=0-$((SHARDS - 1)) \
    --export=ALL,SHARDS="$SHARDS",STUDY="$STUDY",OUT="$OUT",PLANS="${PLANS:-}" \
    "$(dirname "$0")/shard.sbatch")
sbatch --dependency=afterany:"$jid" --export=ALL,OUT="$OUT" "$(dirname "$0")/merge.sbatch"
echo "submitted array $jid ($SHARDS shards) and its merge; results in $OUT"
