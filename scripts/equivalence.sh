#!/usr/bin/env bash
# Records what a build computes, so that two builds (before and after a refactoring) can be
# compared byte for byte:  scripts/equivalence.sh BIN_DIR OUT_DIR, then diff -r OUT_A OUT_B.
#   - simulate: outcome checksums of fixed jobs (both scenarios, and the real wok when
#     ../shared/data/sdss-v-wok or $ASTROCONV_WOK_DIR is there);
#   - train: bundles trained by the same command (paper and clearance features): their bytes (but
#     the creation time and the checksum trailer), four robots' exported libsvm models and
#     `bundle inspect`;
#   - the serving evaluator: every probability of 25 Predicts (12,175 robot queries) and the
#     scores of 1,000 ranked candidates on the default bundle, and of 5 Predicts and 200 ranked
#     candidates on each bundle trained here, through astroconv-server and astroconv-client;
#   - evaluate: metrics.json of a fixed cross-validation;
#   - the CLI's outputs: layout, dataset summary, bundle inspect, field.
# Timings are removed, and the path of the scratch folder replaced, in the JSON before it is
# stored. Takes ~30 s on 2 cores.
set -euo pipefail
BIN=$(cd "$1" && pwd)
OUT=$2
ROOT=$(cd "$(dirname "$0")/.." && pwd)
mkdir -p "$OUT"
OUT=$(cd "$OUT" && pwd)
WORK=$(mktemp -d)
SERVER_PID=
cleanup() {
  if [ -n "$SERVER_PID" ]; then kill "$SERVER_PID" 2>/dev/null || true; wait "$SERVER_PID" 2>/dev/null || true; fi
  rm -rf "$WORK"
}
trap cleanup EXIT
# The programs run from the scratch folder, so that the command lines that files record (a
# bundle's, a dataset's) are as long from one build to another.
mkdir "$WORK/bin"
cp "$BIN/astroconv" "$BIN/astroconv-server" "$BIN/astroconv-client" "$WORK/bin/"
BIN=$WORK/bin
A="$BIN/astroconv"
export EQ_WORK=$WORK
# Drops the keys that differ from run to run (times, paths, dates).
strip() {
  python3 -c '
import json, os, sys
EXACT = {"bundle_id", "checksum", "seconds", "file", "path", "report", "command", "training_data", "created_utc", "threads"}
SUFFIXES = ("_ms", "_seconds", "_per_second", "_utc", "_path")
def volatile(k):
    return k in EXACT or k.endswith(SUFFIXES)
def clean(v):
    if isinstance(v, dict):
        return {k: clean(x) for k, x in v.items() if not volatile(k)}
    if isinstance(v, list):
        return [clean(x) for x in v]
    if isinstance(v, str):
        return v.replace(os.environ["EQ_WORK"], "WORK")
    return v
print(json.dumps(clean(json.load(sys.stdin)), indent=1, sort_keys=True))'
}

for scen in constrained generalized; do
  "$A" simulate --scenario "$scen" --runs 60 --seed 7 --out "$WORK/$scen.h5" --threads 2 --json --quiet | strip > "$OUT/simulate-$scen.json"
  "$A" dataset summary "$WORK/$scen.h5" --json | strip > "$OUT/dataset-summary-$scen.json"
done
"$A" simulate --scenario constrained --robots 37 --runs 200 --seed 3 --json --quiet | strip > "$OUT/simulate-hex37.json"
WOK=${ASTROCONV_WOK_DIR:-$ROOT/../shared/data/sdss-v-wok}
if [ -f "$WOK/positionerTable.csv" ]; then
  "$A" simulate --layout sdss-v-apo --wok-dir "$WOK" --runs 40 --seed 5 --json --quiet | strip > "$OUT/simulate-wok.json"
  "$A" layout --layout sdss-v-apo --wok-dir "$WOK" --json | strip > "$OUT/layout-wok.json"
fi
"$A" layout --json | strip > "$OUT/layout.json"

"$A" train --data "$WORK/constrained.h5" --out "$WORK/c.bundle" --threads 2 --quiet --json > /dev/null
"$A" train --data "$WORK/generalized.h5" --hyper "$ROOT/models/generalized-case1.csv" --out "$WORK/g.bundle" --threads 2 --quiet --json > /dev/null
"$A" train --data "$WORK/constrained.h5" --features clearance --hyper "$ROOT/models/constrained-clearance-case1.csv" --out "$WORK/k.bundle" --threads 2 --quiet --json > /dev/null
# The bundle records its creation time and command: compare the models, not those bytes.
for b in c g k; do
  for r in 0 37 250 486; do
    "$A" bundle export-libsvm "$WORK/$b.bundle" --robot "$r" --out "$WORK/$b.$r.libsvm" > /dev/null
    echo "$r $(sha256sum < "$WORK/$b.$r.libsvm")"
  done > "$OUT/bundle-$b.sha256"
  "$A" bundle inspect "$WORK/$b.bundle" --json | strip > "$OUT/bundle-inspect-$b.json"
  # The bundle's bytes but for its creation time and checksum trailer, with the scratch folder's
  # name (in the recorded command and data path) masked: byte-identical bundles.
  python3 - "$WORK/$b.bundle" "$WORK" > "$OUT/bundle-bytes-$b.sha256" <<'PY'
import hashlib, re, sys
data = open(sys.argv[1], "rb").read()[:-8]
data = data.replace(sys.argv[2].encode(), b"W" * len(sys.argv[2]))
data = re.sub(rb"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ", b"T" * 20, data)
print(len(data), hashlib.sha256(data).hexdigest())
PY
done

"$A" evaluate --data "$WORK/constrained.h5" --folds 3 --sample-per-type 1 --report "$WORK/report" --threads 2 --quiet --json | strip > "$OUT/evaluate.json"
"$A" field --targets-per-robot 2 --priorities 3 --seed 4 --out "$WORK/field.csv" --json | strip > "$OUT/field.json"
sha256sum < "$WORK/field.csv" > "$OUT/field.sha256"

# The serving evaluator on the default bundle and on the three trained here (generalized,
# clearance features), each through a server of its own.
serve() {  # BUNDLE NAME PREDICTS RANKED
  local port=$((20000 + RANDOM % 20000))
  "$BIN/astroconv-server" --models "$1" --listen "127.0.0.1:$port" > "$WORK/server-$2.log" 2>&1 &
  SERVER_PID=$!
  local c=("$BIN/astroconv-client" --target "127.0.0.1:$port")
  for _ in $(seq 100); do "${c[@]}" health > /dev/null 2>&1 && break; sleep 0.1; done
  for s in $(seq 1 "$3"); do
    "${c[@]}" predict --random --seed "$s" --json | strip
  done > "$OUT/predict-$2.json"
  "${c[@]}" rank --random "$4" --seed 11 --top "$4" --json | strip > "$OUT/rank-$2.json"
  kill "$SERVER_PID"
  # SIGTERM is a graceful stop: the server exits 0 (docs/SERVING.md).
  local code=0
  wait "$SERVER_PID" || code=$?
  if [ "$code" -ne 0 ]; then
    echo "equivalence: astroconv-server on $2 exited $code after SIGTERM" >&2
    exit 1
  fi
  SERVER_PID=
}
serve "$ROOT/models/default.bundle" default 25 1000
serve "$WORK/c.bundle" constrained 5 200
serve "$WORK/g.bundle" generalized 5 200
serve "$WORK/k.bundle" clearance 5 200
echo "equivalence: $(ls "$OUT" | wc -l) files in $OUT"
