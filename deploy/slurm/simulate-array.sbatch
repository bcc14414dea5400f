#!/bin/bash
# One shard of a simulation job per array task: task t simulates runs t*PER .. of the job
# (astroconv simulate --first-run), with the job's seed, so the merged dataset equals a
# single-process run of the whole job (same runs, same outcome checksum). Interrupted tasks
# resume where they stopped when resubmitted.
#
#   sbatch --array=0-9 --export=ALL,RUNS=10100,SEED=1,OUT=shards deploy/slurm/simulate-array.sbatch
#   (deploy/slurm/submit.sh does this and the merge; variables below)
#SBATCH --job-name=astroconv-simulate
#SBATCH --cpus-per-task=2
#SBATCH --output=astroconv-simulate-%A_%a.out
set -euo pipefail
: "${RUNS:?RUNS (runs of the whole job) is required}"
: "${SEED:=1}"
: "${SCENARIO:=constrained}"
: "${OUT:=shards}"
: "${BIN:=build/bin}"
: "${LAYOUT_ARGS:=}"   # e.g. "--robots 20000" or "--layout sdss-v-apo --wok-dir ..."
SHARDS="${SHARDS:-${SLURM_ARRAY_TASK_COUNT:?run as an array job}}"
TASK="${SLURM_ARRAY_TASK_ID:?run as an array job}"
PER=$(( (RUNS + SHARDS - 1) / SHARDS ))
FIRST=$(( TASK * PER ))
N=$(( RUNS - FIRST < PER ? RUNS - FIRST : PER ))
mkdir -p "$OUT"
if [ "$N" -le 0 ]; then echo "task $TASK: nothing to do"; exit 0; fi
# shellcheck disable=SC2086
"$BIN/astroconv" simulate --scenario "$SCENARIO" --runs "$N" --first-run "$FIRST" --seed "$SEED" $LAYOUT_ARGS \
  --out "$OUT/shard-$(printf %05d "$FIRST").h5" --resume --threads "${SLURM_CPUS_PER_TASK:-1}" --quiet --json
