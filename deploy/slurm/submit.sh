#!/bin/bash
# The whole sharded pipeline as four dependent jobs: the simulation array (SHARDS tasks), the
# dataset merge, the training array (TRAIN_SHARDS tasks, when BUNDLE is set) and the bundle
# merge. Prints the job ids.
#   RUNS=10100 SEED=1 SHARDS=10 OUT=shards DATASET=data/constrained-10100.h5 \
#     BUNDLE=models/constrained-10100.bundle HYPER=models/constrained-case1.csv TRAIN_SHARDS=8 deploy/slurm/submit.sh
set -euo pipefail
HERE="$(cd "$(dirname "$0")" && pwd)"
: "${RUNS:?}" "${DATASET:?}"
SHARDS="${SHARDS:-10}"
TRAIN_SHARDS="${TRAIN_SHARDS:-4}"
export RUNS SEED="${SEED:-1}" SCENARIO="${SCENARIO:-constrained}" OUT="${OUT:-shards}" BIN="${BIN:-build/bin}" \
       LAYOUT_ARGS="${LAYOUT_ARGS:-}" SHARDS DATASET BUNDLE="${BUNDLE:-}" HYPER="${HYPER:-}" FEATURES="${FEATURES:-}" CLIP="${CLIP:-}" \
       MODELS="${MODELS:-model-shards}" TRAIN_SHARDS
sim=$(sbatch --parsable --array=0-$((SHARDS - 1)) --export=ALL "$HERE/simulate-array.sbatch")
merge=$(sbatch --parsable --dependency=afterok:"$sim" --export=ALL "$HERE/merge.sbatch")
ids="$sim $merge"
if [ -n "$BUNDLE" ]; then
  train=$(sbatch --parsable --dependency=afterok:"$merge" --array=0-$((TRAIN_SHARDS - 1)) --export=ALL "$HERE/train-array.sbatch")
  bundle=$(sbatch --parsable --dependency=afterok:"$train" --export=ALL "$HERE/bundle-merge.sbatch")
  ids="$ids $train $bundle"
fi
echo "$ids"
