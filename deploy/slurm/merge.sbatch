#!/bin/bash
# Merges the shards of a simulation job into one dataset (checked: one job, contiguous,
# complete): the single-process dataset, run for run.
#   sbatch --dependency=afterok:SIMJOB --export=ALL,OUT=shards,DATASET=data/job.h5 merge.sbatch
#SBATCH --job-name=astroconv-merge
#SBATCH --cpus-per-task=1
#SBATCH --output=astroconv-merge-%j.out
set -euo pipefail
: "${OUT:=shards}"
: "${DATASET:?DATASET (the merged dataset) is required}"
: "${BIN:=build/bin}"
"$BIN/astroconv" dataset merge --out "$DATASET" --overwrite --json "$OUT"/shard-*.h5
