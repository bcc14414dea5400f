#!/bin/bash
# Merges the shards of a simulation job into one dataset (checked: one job, contiguous,
# complete), then optionally trains the bundle on it.
#   sbatch --dependency=afterok:JOBID --export=ALL,OUT=shards,DATASET=data/job.h5[,BUNDLE=models/job.bundle] merge.sbatch
#SBATCH --job-name=astroconv-merge
#SBATCH --cpus-per-task=2
#SBATCH --output=astroconv-merge-%j.out
set -euo pipefail
: "${OUT:=shards}"
: "${DATASET:?DATASET (the merged dataset) is required}"
: "${BIN:=build/bin}"
"$BIN/astroconv" dataset merge --out "$DATASET" --overwrite --json "$OUT"/shard-*.h5
if [ -n "${BUNDLE:-}" ]; then
  "$BIN/astroconv" train --data "$DATASET" ${HYPER:+--hyper "$HYPER"} --out "$BUNDLE" \
    --threads "${SLURM_CPUS_PER_TASK:-1}" --quiet --json
fi
