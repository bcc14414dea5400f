#!/usr/bin/env bash
# The optimizer through the server (issue 13 goal: p50 <= 200 ms per 487-robot field on 2 cores):
# starts astroconv-server on BUNDLE, makes N fields and their baseline assignments, then times
# `astroconv-client optimize --initial` (the search alone; the baseline planner's integer program
# is the planner's own step) with the given budget, and prints one JSON line: the CPU, the call
# time p50/p90 (client side, the whole RPC), the moves tried p50 and the mean objective gain.
# Usage: scripts/optimize-bench.sh BUNDLE [N=20] [BUDGET_MS=150] [BIN=build/bin]
set -euo pipefail
BUNDLE="$1"
N="${2:-20}"
BUDGET="${3:-150}"
BIN="${4:-build/bin}"
WORK=$(mktemp -d /tmp/astroconv-optbench-XXXXXX)
SERVER_PID=""
cleanup() { [ -n "$SERVER_PID" ] && kill "$SERVER_PID" 2>/dev/null; wait 2>/dev/null; rm -rf "$WORK"; }
trap cleanup EXIT
"$BIN/astroconv-server" --models "$BUNDLE" --listen 127.0.0.1:0 --port-file "$WORK/port" >"$WORK/server.log" 2>&1 &
SERVER_PID=$!
for _ in $(seq 200); do [ -s "$WORK/port" ] && break; sleep 0.1; done
[ -s "$WORK/port" ] || { echo "optimize-bench: the server did not start" >&2; cat "$WORK/server.log" >&2; exit 1; }
T="127.0.0.1:$(cat "$WORK/port")"
LAYOUT=$("$BIN/astroconv" bundle inspect "$BUNDLE" --json | python3 -c "import json,sys; print(json.load(sys.stdin)['layout'])")
SCENARIO=$("$BIN/astroconv" bundle inspect "$BUNDLE" --json | python3 -c "import json,sys; print(json.load(sys.stdin)['scenario'])")
for k in $(seq "$N"); do
  "$BIN/astroconv" field --layout "$LAYOUT" --seed "$k" --out "$WORK/f$k.csv" >/dev/null
  "$BIN/astroconv" assign --layout "$LAYOUT" --scenario "$SCENARIO" --field "$WORK/f$k.csv" --seed "$k" --out "$WORK/a$k.csv" >/dev/null
done
for k in $(seq "$N"); do
  "$BIN/astroconv-client" --target "$T" --deadline-ms 60000 optimize --field "$WORK/f$k.csv" --initial "$WORK/a$k.csv" \
    --budget-ms "$BUDGET" --seed "$k" --out "$WORK/o$k.csv" --json >"$WORK/o$k.json"
done
python3 - "$WORK" "$N" "$BUDGET" "$BUNDLE" <<'PY'
import json, sys, statistics
work, n, budget, bundle = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
rs = [json.load(open(f"{work}/o{k}.json")) for k in range(1, n + 1)]
calls = sorted(r["call_ms"] for r in rs)
cpu = next((l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name")), "?")
print(json.dumps({"cpu": cpu, "cores": len([l for l in open("/proc/cpuinfo") if l.startswith("processor")]),
                  "bundle": bundle, "fields": n, "budget_ms": budget,
                  "call_ms_p50": statistics.median(calls), "call_ms_p90": calls[int(0.9 * (n - 1))],
                  "search_ms_p50": statistics.median(r["elapsed_ms"] for r in rs),
                  "moves_p50": statistics.median(int(r["moves_tried"]) for r in rs),
                  "objective_gain_mean": statistics.mean(r["objective_after"] - r["objective_before"] for r in rs)}))
PY
