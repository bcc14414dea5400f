#!/bin/bash
# Assembles the model shards of train-array.sbatch into the bundle.
#   sbatch --dependency=afterok:TRAINJOB --export=ALL,DATASET=...,MODELS=...,BUNDLE=... bundle-merge.sbatch
#SBATCH --job-name=astroconv-bundle
#SBATCH --cpus-per-task=1
#SBATCH --output=astroconv-bundle-%j.out
set -euo pipefail
: "${DATASET:?}" "${BUNDLE:?}"
: "${MODELS:=model-shards}"
: "${BIN:=build/bin}"
"$BIN/astroconv" bundle merge --data "$DATASET" --out "$BUNDLE" --json "$MODELS"/part-*.models
