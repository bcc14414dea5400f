#!/usr/bin/env bash
# End-to-end tests of astroconv-server and astroconv-client as an operator and a planner use them:
# environment configuration, health, predict/rank/info/bench outputs, assignment files, errors,
# SIGHUP and file-change reloads, a corrupt bundle on reload, metrics, JSON logs, SIGTERM under
# load, and the Python client's planner loop. Usage: serving_cli_test.sh BIN_DIR SOURCE_DIR
set -u
BIN="$1"
SRC="$2"
WORK=$(mktemp -d /tmp/astroconv-serving-XXXXXX)
SERVER_PID=""
cleanup() { [ -n "$SERVER_PID" ] && kill -9 "$SERVER_PID" 2>/dev/null; rm -rf "$WORK"; }
trap cleanup EXIT
PY=/usr/bin/python3
. "$SRC/tests/lib/checks.sh"
C="$BIN/astroconv-client"

# Two small bundles (different data, so different ids) and a generalized one.
"$BIN/astroconv" simulate --runs 40 --seed 31 --out "$WORK/a.h5" --quiet >/dev/null
"$BIN/astroconv" simulate --runs 40 --seed 32 --out "$WORK/b.h5" --quiet >/dev/null
"$BIN/astroconv" train --data "$WORK/a.h5" --out "$WORK/a.bundle" --quiet >/dev/null
"$BIN/astroconv" train --data "$WORK/b.h5" --out "$WORK/b.bundle" --quiet >/dev/null
ID_A=$("$BIN/astroconv" bundle inspect "$WORK/a.bundle" --json | "$PY" -c "import json,sys; print(json.load(sys.stdin)['checksum'])")
ID_B=$("$BIN/astroconv" bundle inspect "$WORK/b.bundle" --json | "$PY" -c "import json,sys; print(json.load(sys.stdin)['checksum'])")
cp "$WORK/a.bundle" "$WORK/live.bundle"

# start_server LOG [ARGS...]: configured by the environment (as in a container), flags added.
start_server() {
  local log="$1"; shift
  rm -f "$WORK/port"
  ASTROCONV_MODELS="$WORK/live.bundle" ASTROCONV_LISTEN=127.0.0.1:0 ASTROCONV_PORT_FILE="$WORK/port" \
    "$BIN/astroconv-server" "$@" >"$log" 2>&1 &
  SERVER_PID=$!
  for _ in $(seq 100); do [ -s "$WORK/port" ] && break; sleep 0.1; done
  T="127.0.0.1:$(cat "$WORK/port" 2>/dev/null)"
}

# ---- usage errors
expect_error "server needs a bundle" 2 "--models (or ASTROCONV_MODELS) is required" "$BIN/astroconv-server" --listen 127.0.0.1:0
expect_error "server bad log format" 2 "--log-format" "$BIN/astroconv-server" --models "$WORK/a.bundle" --log-format xml
expect_error "server missing bundle" 1 "cannot open" "$BIN/astroconv-server" --models "$WORK/none.bundle" --listen 127.0.0.1:0
expect_error "server unknown flag" 2 "unknown flag" "$BIN/astroconv-server" --modles x
expect_error "server tls key without cert" 2 "--tls-cert and --tls-key go together" "$BIN/astroconv-server" --models "$WORK/a.bundle" --listen 127.0.0.1:0 --tls-key x

# ---- a server from the environment, with metrics and JSON logs
MPORT=$((20000 + RANDOM % 20000))
start_server "$WORK/server.log" --metrics-listen "127.0.0.1:$MPORT" --log-format json --watch-interval 0.2
check "server started from ASTROCONV_* variables" [ -s "$WORK/port" ]
check "startup log names the environment" grep -q 'ASTROCONV_MODELS' "$WORK/server.log"
check "health SERVING" [ "$("$C" --target "$T" health)" = "SERVING" ]
ASTROCONV_TARGET="$T" "$C" info --json >"$WORK/info.json"
check "client target from ASTROCONV_TARGET; info json" [ "$(json "$WORK/info.json" 'd["robots"], d["scenario"], d["bundle"]["bundle_id"]')" = "487 constrained $ID_A" ]
"$C" --target "$T" predict --random --seed 4 --json >"$WORK/p.json"
check "predict json" [ "$(json "$WORK/p.json" 'len(d["robots"]), 0 < d["predicted_convergence_rate"] < 1, d["robots_total"], d["bundle"]["bundle_id"], sorted(d["robots"][0])')" = "487 True 487 $ID_A ['converges', 'decision_value', 'hole_id', 'offline', 'parity', 'positioner_id', 'probability', 'robot_id', 'x_mm', 'y_mm']" ]
check "predict json rate is the mean probability" [ "$(json "$WORK/p.json" 'abs(sum(r["probability"] for r in d["robots"]) / 487 - d["predicted_convergence_rate"]) < 1e-9')" = "True" ]
"$C" --target "$T" predict --random --seed 4 --threshold 0.5 --map "$WORK/map.svg" >"$WORK/p.txt"
check "predict text" grep -q "^predicted swarm convergence rate 0\.[0-9]*: [0-9]* of 487 robots predicted to converge (threshold 0.500 met)" "$WORK/p.txt"
check "predict table" [ "$(grep -c '^ *[0-9]* .* \(yes\|no\) ' "$WORK/p.txt")" -eq 487 ]
check "predict map: title with the label, rate and bundle" grep -q ">random-seed-4: predicted rate 0\.[0-9]* ([0-9]* of 487 robots converge), bundle $ID_A</text>" "$WORK/map.svg"
check "predict map: colour scale and legend" [ "$(grep -c '>P(converge)</text>\|>robot base</text>\|>predicted not to converge ([0-9]*)</text>\|>0.50</text>' "$WORK/map.svg")" -eq 4 ]
check "predict map: a base and a target for every robot" [ "$(grep -c '^<circle .* fill="#' "$WORK/map.svg")" -ge 974 ]
"$C" --target "$T" predict --random --seed 4 --map "$WORK/map.png" >/dev/null
check "predict map as PNG" [ "$(head -c 4 "$WORK/map.png" | od -An -c | tr -d ' ')" = "211PNG" ]
code=0
"$C" --target "$T" predict --random --seed 4 --map "$WORK/map.jpg" >/dev/null 2>"$WORK/map.err" || code=$?
check "predict map: a .jpg is refused (exit $code)" [ "$code" -eq 2 ]
check "and the message says which files" grep -q "want a .png or .svg file" "$WORK/map.err"
# The same assignment as a CSV and as a JSON file.
"$BIN/astroconv" simulate --runs 1 --seed 77 --out "$WORK/one.h5" --quiet >/dev/null
"$BIN/astroconv" dataset export --data "$WORK/one.h5" --csv "$WORK/one-run.csv" >/dev/null
{ echo "robot_id,x_mm,y_mm,parity"; awk -F, 'NR > 1 { print $2 "," $3 "," $4 "," $5 }' "$WORK/one-run.csv"; } >"$WORK/assignment.csv"
"$C" --target "$T" predict --assignment "$WORK/assignment.csv" --json >"$WORK/csv.json"
check "predict --assignment CSV" [ "$(json "$WORK/csv.json" 'len(d["robots"])')" = "487" ]
"$PY" -c "
import csv, json, sys
rows = list(csv.DictReader(open(sys.argv[1])))
json.dump({'label': 'from-json', 'targets': [{'robot_id': int(r['robot_id']), 'x_mm': float(r['x_mm']), 'y_mm': float(r['y_mm'])} for r in rows]}, open(sys.argv[2], 'w'))
" "$WORK/assignment.csv" "$WORK/assignment.json"
"$C" --target "$T" predict --assignment "$WORK/assignment.json" --json >"$WORK/js.json"
check "predict --assignment JSON equals CSV" [ "$(json "$WORK/js.json" 'd["predicted_convergence_rate"], d["label"]')" = "$(json "$WORK/csv.json" 'd["predicted_convergence_rate"]') from-json" ]
sed '3s/^\([0-9]*\),[^,]*,/\1,1e9,/' "$WORK/assignment.csv" >"$WORK/far.csv"
expect_error "server refuses an unreachable target" 1 "INVALID_ARGUMENT: assignment.targets\[1\] (robot 1): target" "$C" --target "$T" predict --assignment "$WORK/far.csv"
printf 'robot_id,x_mm,y_mm\n0,abc,1\n' >"$WORK/bad.csv"
expect_error "client reports a bad CSV line" 2 "bad.csv:2: column 'x_mm': 'abc' is not a finite number" "$C" --target "$T" predict --assignment "$WORK/bad.csv"
printf '{"targets": [{"robot": 1}]}' >"$WORK/bad.json"
expect_error "client reports bad JSON" 2 "not a valid Assignment in JSON" "$C" --target "$T" predict --assignment "$WORK/bad.json"
expect_error "client unknown command" 2 "unknown command 'predcit'" "$C" --target "$T" predcit
"$C" --target "$T" rank --random 12 --seed 3 --top 5 --threshold 0.6 --json >"$WORK/rank.json"
check "rank json" [ "$(json "$WORK/rank.json" 'd["candidates"], len(d["ranked"]), all(d["ranked"][k]["predicted_convergence_rate"] >= d["ranked"][k+1]["predicted_convergence_rate"] for k in range(4))')" = "12 5 True" ]
"$C" --target "$T" bench --requests 60 --concurrency 2 --json >"$WORK/bench.json"
check "bench json" [ "$(json "$WORK/bench.json" 'sorted(k for k in ["requests","errors","p50_ms","p90_ms","p99_ms","qps"] if k in d) == sorted(["requests","errors","p50_ms","p90_ms","p99_ms","qps"]), d["requests"], d["errors"], d["p50_ms"] <= d["p90_ms"] <= d["p99_ms"], d["qps"] > 0')" = "True 60 0 True True" ]

# ---- the Python client: the planner loop example, and a clear error
export PYTHONPATH="$BIN/../python:$SRC/client/python"
"$PY" "$SRC/client/python/examples/planner_loop.py" --target "$T" --threshold 0.0 --rounds 2 --candidates 3 >"$WORK/loop.txt"
check "python planner loop meets a threshold" [ "$(tail -1 "$WORK/loop.txt" | "$PY" -c "import json,sys; d=json.load(sys.stdin); print(d['found'], d['best']['robots'], d['best']['bundle'])")" = "True 487 $ID_A" ]
code=0
"$PY" "$SRC/client/python/examples/planner_loop.py" --target "$T" --threshold 1.0 --rounds 2 --candidates 2 >"$WORK/loop2.txt" || code=$?
check "python planner loop gives up after its rounds (exit 1, got $code)" [ "$code" -eq 1 ]
check "python planner loop says it found none" grep -q '"found": false' "$WORK/loop2.txt"
check "python client gets INVALID_ARGUMENT for a missing robot" "$PY" -c "
import random, sys, numpy as np, astroconv_client as ac
c = ac.Client(sys.argv[1]); info = c.info()
x, y, _ = ac.random_targets(info, random.Random(1))
keep = np.arange(info.robots) != 5
try:
    c.predict(x[keep], y[keep], robot_ids=np.flatnonzero(keep)); sys.exit(1)
except ac.InvalidArgumentError as e:
    sys.exit(0 if 'robot 5 missing' in e.details else 1)
" "$T"

# ---- the planner loop through the server (issue 13 §4): astroconv-client optimize and Python
"$BIN/astroconv" field --seed 6 --out "$WORK/field.csv" >/dev/null
"$BIN/astroconv" assign --field "$WORK/field.csv" --seed 3 --out "$WORK/base.csv" >/dev/null
"$C" --target "$T" optimize --field "$WORK/field.csv" --initial "$WORK/base.csv" --max-moves 300 --budget-ms 20000 --seed 2 --out "$WORK/opt.csv" --json >"$WORK/opt.json"
check "client optimize json" [ "$(json "$WORK/opt.json" 'd["moves_tried"], d["objective_after"] > d["objective_before"], d["per_priority_after"] == d["per_priority_before"], d["bundle"]["bundle_id"], d["out"].endswith("opt.csv")')" = "300 True True $ID_A True" ]
"$BIN/astroconv" optimize --bundle "$WORK/live.bundle" --field "$WORK/field.csv" --initial "$WORK/base.csv" --max-moves 300 --budget-ms 0 --seed 2 --out "$WORK/opt-offline.csv" >/dev/null
check "the server's assignment is the offline optimizer's, byte for byte" cmp -s "$WORK/opt.csv" "$WORK/opt-offline.csv"
"$BIN/astroconv" simulate --assignment "$WORK/opt.csv" --json --quiet >"$WORK/opt-sim.json"
check "the served assignment simulates without collisions" [ "$(json "$WORK/opt-sim.json" 'd["collisions"], d["runs"]')" = "0 1" ]
"$C" --target "$T" --deadline-ms 60000 optimize --field "$WORK/field.csv" --budget-ms 100 --out "$WORK/opt-base.csv" --json >"$WORK/opt-base.json"
check "client optimize from the server's baseline" [ "$(json "$WORK/opt-base.json" 'd["baseline_ms"] > 0, 0 < d["elapsed_ms"] < 1000')" = "True True" ]
printf 'robot_id,converged\n7,0\n8,0\n9,1\n' >"$WORK/dead.csv"
"$C" --target "$T" optimize --field "$WORK/field.csv" --initial "$WORK/base.csv" --repair "$WORK/dead.csv" --out "$WORK/rep.csv" >"$WORK/rep.txt"
check "client optimize --repair names its change" grep -q '^robot [78]: \(give up its target\|retarget to [0-9]*\)$' "$WORK/rep.txt"
expect_error "client optimize: budget 0" 1 "INVALID_ARGUMENT: budget_ms: 0" "$C" --target "$T" optimize --field "$WORK/field.csv" --initial "$WORK/base.csv" --budget-ms 0 --out "$WORK/x.csv"
printf 'target_id,x_mm,y_mm,priority\n' >"$WORK/empty-field.csv"
expect_error "client optimize: empty field" 1 "INVALID_ARGUMENT: field: empty" "$C" --target "$T" optimize --field "$WORK/empty-field.csv" --out "$WORK/x.csv"
expect_error "client optimize: bad mode" 2 "--mode is keep-counts or trade" "$C" --target "$T" optimize --field "$WORK/field.csv" --mode best --out "$WORK/x.csv"
check "python optimize: keep-counts, the same as the CLI's, and repair" "$PY" -c "
import sys, astroconv_client as ac
field = ac.read_field_csv(sys.argv[2])
initial = ac.read_assignment_csv(sys.argv[3])
cli = ac.read_assignment_csv(sys.argv[4])
with ac.Client(sys.argv[1]) as c:
    r = c.optimize(field, initial=initial, budget_ms=20000, max_moves=300, seed=2)
    got = r.initial()
    assert r.moves_tried == 300 and r.objective_after > r.objective_before
    assert all(got[i][:2] == cli[i][:2] for i in cli), 'differs from the CLI'
    fixed = c.optimize(field, initial=got, mode='repair', deadlocked=[3, 4], changes=2)
    assert sorted(ch.robot_id for ch in fixed.changes) == [3, 4], fixed.changes
    try:
        c.optimize(field, initial=initial, mode='sideways'); sys.exit(1)
    except ValueError:
        pass
" "$T" "$WORK/field.csv" "$WORK/base.csv" "$WORK/opt.csv"

check "server reflection lists the services" "$PY" -c "
import sys, grpc
sys.path.insert(0, sys.argv[2])
import reflection_pb2 as pb, reflection_pb2_grpc as rpc
stub = rpc.ServerReflectionStub(grpc.insecure_channel(sys.argv[1]))
names = {s.name for r in stub.ServerReflectionInfo(iter([pb.ServerReflectionRequest(list_services='')]), timeout=5)
         for s in r.list_services_response.service}
sys.exit(0 if {'astroconv.v1.ConvergencePredictor', 'grpc.health.v1.Health'} <= names else 1)
" "$T" "$BIN/../python/testing"

# ---- request bodies that are not valid messages (issue 11 §3): INVALID_ARGUMENT naming the type,
# counted in the metrics, logged in the server's format (the JSON log check below).
check "bad bodies get INVALID_ARGUMENT naming the request type" "$PY" -c "
import sys, grpc
ch = grpc.insecure_channel(sys.argv[1])
bodies = [bytes([0, 0xff, 0x13, 0x77]), bytes([0x0a, 0x7f, 1, 2]), bytes([0x18] + [0xff] * 10 + [1]),
          bytes([0x0a, 4, 0x12, 2, 0xff, 0xfe])]  # the last: a label that is not UTF-8
for method, kind in [('Predict', 'PredictRequest'), ('RankAssignments', 'RankRequest')]:
    call = ch.unary_unary('/astroconv.v1.ConvergencePredictor/' + method)
    for b in bodies:
        try:
            call(b, timeout=5); sys.exit('%s accepted %r' % (method, b))
        except grpc.RpcError as e:
            if e.code() != grpc.StatusCode.INVALID_ARGUMENT or 'astroconv.v1.' + kind not in e.details():
                sys.exit('%s %r: %s %s' % (method, b, e.code(), e.details()))
" "$T"
check "a label that is not UTF-8 is not a raw libprotobuf line" bash -c "! grep -q 'libprotobuf ERROR' '$WORK/server.log'"

# ---- reloads: SIGHUP, the file watch, a corrupt bundle
cp "$WORK/b.bundle" "$WORK/live.tmp" && mv "$WORK/live.tmp" "$WORK/live.bundle"
kill -HUP "$SERVER_PID"
sleep 1
check "SIGHUP (or the watch) loads the new bundle" [ "$("$C" --target "$T" info --json | "$PY" -c "import json,sys; print(json.load(sys.stdin)['bundle']['bundle_id'])")" = "$ID_B" ]
cp "$WORK/a.bundle" "$WORK/live.tmp" && mv "$WORK/live.tmp" "$WORK/live.bundle"
for _ in $(seq 30); do
  [ "$("$C" --target "$T" info --json | "$PY" -c "import json,sys; print(json.load(sys.stdin)['bundle']['bundle_id'])")" = "$ID_A" ] && break; sleep 0.1
done
check "the file watch reloads a changed bundle" [ "$("$C" --target "$T" info --json | "$PY" -c "import json,sys; print(json.load(sys.stdin)['bundle']['bundle_id'])")" = "$ID_A" ]
head -c 5000 "$WORK/b.bundle" >"$WORK/live.tmp" && mv "$WORK/live.tmp" "$WORK/live.bundle"
kill -HUP "$SERVER_PID"
sleep 1
check "a corrupt bundle is refused and logged" grep -q '"msg":"reload refused; the old bundle keeps serving"' "$WORK/server.log"
check "the old bundle keeps serving" [ "$("$C" --target "$T" predict --random --seed 2 --json | "$PY" -c "import json,sys; print(json.load(sys.stdin)['bundle']['bundle_id'])")" = "$ID_A" ]
check "json logs: every line is one JSON object" "$PY" -c "
import json, sys
for line in open(sys.argv[1]):
    d = json.loads(line); assert 'ts' in d and 'level' in d and 'msg' in d
" "$WORK/server.log"
if command -v curl >/dev/null; then
  curl -s "127.0.0.1:$MPORT/metrics" >"$WORK/metrics.txt"
  check "metrics: requests by method and code" grep -q '^astroconv_requests_total{code="OK",method="Predict"} [1-9]' "$WORK/metrics.txt"
  check "metrics: invalid requests counted" grep -q '^astroconv_requests_total{code="INVALID_ARGUMENT",method="Predict"}' "$WORK/metrics.txt"
  check "metrics: unparsable RankAssignments bodies counted" grep -q '^astroconv_requests_total{code="INVALID_ARGUMENT",method="RankAssignments"} [4-9]' "$WORK/metrics.txt"
  check "metrics: latency histogram" grep -q '^astroconv_request_duration_seconds_bucket{method="Predict",le="0.005"}' "$WORK/metrics.txt"
  check "metrics: reloads" grep -q '^astroconv_bundle_reloads_total{result="failed"} [1-9]' "$WORK/metrics.txt"
  check "metrics: served bundle" grep -q "^astroconv_bundle_info{bundle_id=\"$ID_A\"" "$WORK/metrics.txt"
else
  echo "SKIP metrics (curl not installed)"
fi

# ---- SIGTERM while under load: in-flight calls finish, exit 0
cp "$WORK/a.bundle" "$WORK/live.tmp" && mv "$WORK/live.tmp" "$WORK/live.bundle"
"$C" --target "$T" bench --requests 100000 --concurrency 4 --json >"$WORK/load.json" 2>/dev/null &
LOAD=$!
sleep 1
kill -TERM "$SERVER_PID"
code=0
wait "$SERVER_PID" || code=$?
SERVER_PID=""
load_code=0
wait "$LOAD" || load_code=$?
# The bench exits 1 when some calls failed, as those after the shutdown must.
check "the load's bench ran to its end (exit 0 or 1, got $load_code)" [ "$load_code" -le 1 ]
check "SIGTERM under load exits 0" [ "$code" -eq 0 ]
check "SIGTERM logged a graceful stop" grep -q '"msg":"stopped"' "$WORK/server.log"
check "calls before the shutdown were answered" [ "$(json "$WORK/load.json" 'd["requests"] > d["errors"]')" = "True" ]

# ---- SIGTERM with an idle client connection open (issue 11 §6): the server ends the connection
# at once instead of waiting out the grace period (10 s; it took 6-12 s).
start_server "$WORK/server2.log" --metrics-listen "127.0.0.1:$((MPORT + 1))" --shutdown-grace 10
"$PY" -c "
import sys, time, grpc
ch = grpc.insecure_channel(sys.argv[1])
ch.unary_unary('/astroconv.v1.ConvergencePredictor/GetModelInfo')(b'', timeout=5)
open(sys.argv[2], 'w').write('connected')
time.sleep(30)
" "$T" "$WORK/idle.ready" &
IDLE=$!
for _ in $(seq 100); do [ -s "$WORK/idle.ready" ] && break; sleep 0.1; done
check "an idle client is connected" [ -s "$WORK/idle.ready" ]
t0=$(date +%s%N)
kill -TERM "$SERVER_PID"
code=0
wait "$SERVER_PID" || code=$?
t1=$(date +%s%N)
SERVER_PID=""
kill "$IDLE"
wait "$IDLE" 2>/dev/null || true  # killed on purpose: its status is the signal's
ms=$(( (t1 - t0) / 1000000 ))
check "SIGTERM with an idle connection exits 0 (got $code)" [ "$code" -eq 0 ]
check "SIGTERM with an idle connection exits within 2 s (took $ms ms)" [ "$ms" -lt 2000 ]

summary
