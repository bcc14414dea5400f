#!/bin/bash
# Submits a sharded simulation (an array of SHARDS tasks) and its merge (and training, with
# BUNDLE set) as a dependent job. Prints the two job ids.
#   RUNS=10100 SEED=1 SHARDS=10 OUT=shards DATASET=data/constrained-10100.h5 \
#     BUNDLE=models/constrained-10100.bundle HYPER=models/constrained-case1.csv deploy/slurm/submit.sh
set -euo pipefail
HERE="$(cd "$(dirname "$0")" && pwd)"
: "${RUNS:?}" "${DATASET:?}"
SHARDS="${SHARDS:-10}"
export RUNS SEED="${SEED:-1}" SCENARIO="${SCENARIO:-constrained}" OUT="${OUT:-shards}" BIN="${BIN:-build/bin}" \
       LAYOUT_ARGS="${LAYOUT_ARGS:-}" SHARDS DATASET BUNDLE="${BUNDLE:-}" HYPER="${HYPER:-}"
sim=$(sbatch --parsable --array=0-$((SHARDS - 1)) --export=ALL "$HERE/simulate-array.sbatch")
merge=$(sbatch --parsable --dependency=afterok:"$sim" --export=ALL "$HERE/merge.sbatch")
echo "$sim $merge"
