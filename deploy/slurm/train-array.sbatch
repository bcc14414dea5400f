#!/bin/bash
# One contiguous range of robots per array task (astroconv train --shard K/N): every task uses
# the same dataset, calibration split, hyperparameters and features, so the merged bundle holds
# exactly the models one `astroconv train` makes.
#   sbatch --array=0-7 --export=ALL,DATASET=data/job.h5,MODELS=models-parts train-array.sbatch
#SBATCH --job-name=astroconv-train
#SBATCH --cpus-per-task=2
#SBATCH --output=astroconv-train-%A_%a.out
set -euo pipefail
: "${DATASET:?DATASET is required}"
: "${MODELS:=model-shards}"
: "${BIN:=build/bin}"
N="${TRAIN_SHARDS:-${SLURM_ARRAY_TASK_COUNT:?run as an array job}}"
K="${SLURM_ARRAY_TASK_ID:?run as an array job}"
mkdir -p "$MODELS"
# FEATURES and CLIP: the feature set and its clip (models/teacher-30000.recipe: approach, 2).
"$BIN/astroconv" train --data "$DATASET" ${HYPER:+--hyper "$HYPER"} ${FEATURES:+--features "$FEATURES"} \
  ${CLIP:+--clearance-clip "$CLIP"} \
  --shard "$K/$N" --out "$MODELS/part-$(printf %04d "$K").models" --threads "${SLURM_CPUS_PER_TASK:-1}" --quiet --json
