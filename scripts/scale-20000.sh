#!/usr/bin/env bash
# A 20,000-robot focal plane through the whole path, sharded as the Slurm arrays shard it
# (deploy/slurm; here the shards run one after the other on this machine): simulate RUNS runs
# in SHARDS shards and merge them, train the 20,000 models in TRAIN_SHARDS shards and merge the
# bundle, serve it, and time 20,000-robot Predict calls with astroconv-client bench.
# Figures in docs/BENCHMARKS.md ("Scale"). Usage: scripts/scale-20000.sh [WORKDIR]
set -euo pipefail
cd "$(dirname "$0")/.."
W="${1:-data/scale-20000}"
RUNS="${RUNS:-40}" SHARDS="${SHARDS:-4}" TRAIN_SHARDS="${TRAIN_SHARDS:-4}" ROBOTS="${ROBOTS:-20000}"
B=build/bin
mkdir -p "$W/shards" "$W/models"
t() { /usr/bin/time -f "%e s, %M KB max resident" "$@"; }
PER=$(( (RUNS + SHARDS - 1) / SHARDS ))
echo "== simulate: $RUNS runs of $ROBOTS robots in $SHARDS shards"
for k in $(seq 0 $((SHARDS - 1))); do
  first=$((k * PER)); n=$(( RUNS - first < PER ? RUNS - first : PER ))
  t "$B/astroconv" simulate --robots "$ROBOTS" --runs "$n" --first-run "$first" --seed 7 \
    --out "$W/shards/shard-$(printf %05d $first).h5" --resume --quiet --json
done
t "$B/astroconv" dataset merge --out "$W/data.h5" --overwrite --json "$W"/shards/shard-*.h5
echo "== train: $ROBOTS models in $TRAIN_SHARDS shards"
for k in $(seq 0 $((TRAIN_SHARDS - 1))); do
  t "$B/astroconv" train --data "$W/data.h5" --shard "$k/$TRAIN_SHARDS" --out "$W/models/part-$k.models" --quiet --json
done
t "$B/astroconv" bundle merge --data "$W/data.h5" --out "$W/scale.bundle" --json "$W"/models/part-*.models
echo "== serve"
rm -f "$W/port"
"$B/astroconv-server" --models "$W/scale.bundle" --listen 127.0.0.1:0 --port-file "$W/port" >"$W/server.log" 2>&1 &
PID=$!
trap 'kill $PID 2>/dev/null || true' EXIT
for _ in $(seq 300); do [ -s "$W/port" ] && break; sleep 0.1; done
T="127.0.0.1:$(cat "$W/port")"
grep -o 'load_seconds=[0-9.]* startup_seconds=[0-9.]*' "$W/server.log"
"$B/astroconv-client" --target "$T" --deadline-ms 30000 predict --random --seed 1 >"$W/predict.txt"
head -2 "$W/predict.txt"
"$B/astroconv-client" --target "$T" --deadline-ms 30000 bench --requests 50 --concurrency 1 --json
grep VmRSS "/proc/$PID/status"
