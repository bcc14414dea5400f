#!/bin/bash
# Cross-validation across robots: array task K of N evaluates every N-th robot from K
# (astroconv evaluate --robots), each into its own report directory REPORTS/task-K; then
# deploy/slurm/cv-combine.py REPORTS gives the swarm figures of all of them (weighted by robots).
#   sbatch --array=0-15 --export=ALL,DATASET=data/constrained-10100.h5,HYPER=models/constrained-case1.csv cv-array.sbatch
#SBATCH --job-name=astroconv-cv
#SBATCH --cpus-per-task=2
#SBATCH --output=astroconv-cv-%A_%a.out
set -euo pipefail
: "${DATASET:?}" "${REPORTS:=reports/cv}" "${FOLDS:=10}" "${BIN:=build/bin}"
N="${SLURM_ARRAY_TASK_COUNT:?run as an array job}"
K="${SLURM_ARRAY_TASK_ID:?run as an array job}"
R=$("$BIN/astroconv" dataset summary "$DATASET" --json | /usr/bin/python3 -c "import json,sys; print(json.load(sys.stdin)['robots'])")
ROBOTS=$(seq -s, "$K" "$N" $((R - 1)))
"$BIN/astroconv" evaluate --data "$DATASET" --folds "$FOLDS" --robots "$ROBOTS" ${HYPER:+--hyper "$HYPER"} \
  ${FEATURES:+--features "$FEATURES"} --no-rate --report "$REPORTS/task-$K" --threads "${SLURM_CPUS_PER_TASK:-1}" --quiet --json
