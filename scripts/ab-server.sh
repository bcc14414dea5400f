#!/usr/bin/env bash
# A/B of two astroconv-server builds on one bundle, as docs/BENCHMARKS.md records them: fresh
# servers alternating (A, B, A, B, ...), each given 50 warm-up requests, then bench at
# concurrency 1 and 4 and one RankAssignments of 256 random candidates. Prints one line per
# server and round; fails if a command fails or a bench reports errors.
# Usage: scripts/ab-server.sh A_BIN_DIR B_BIN_DIR BUNDLE [ROUNDS (default 3)]
#   e.g. git worktree add /tmp/old HEAD~1 && cmake -S /tmp/old -B /tmp/old/build -G Ninja \
#        -DCMAKE_BUILD_TYPE=Release && cmake --build /tmp/old/build --target astroconv-server
#        scripts/ab-server.sh /tmp/old/build/bin build/bin models/default.bundle
set -euo pipefail
[ $# -ge 3 ] || { echo "usage: scripts/ab-server.sh A_BIN_DIR B_BIN_DIR BUNDLE [ROUNDS]" >&2; exit 2; }
A=$1 B=$2 BUNDLE=$3 ROUNDS=${4:-3}
C="$(cd "$(dirname "$0")/.." && pwd)/build/bin/astroconv-client"
WORK=$(mktemp -d)
PID=""
trap '[ -n "$PID" ] && kill -9 "$PID" 2>/dev/null; rm -rf "$WORK"' EXIT
field() { /usr/bin/python3 -c "import json,sys; d=json.load(open(sys.argv[1])); print($2)" "$1"; }
echo "ab-server: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), $(nproc) cores, bundle $BUNDLE"
for round in $(seq "$ROUNDS"); do
  for who in A B; do
    dir=$([ $who = A ] && echo "$A" || echo "$B")
    rm -f "$WORK/port"
    "$dir/astroconv-server" --models "$BUNDLE" --listen 127.0.0.1:0 --port-file "$WORK/port" >"$WORK/$who.log" 2>&1 &
    PID=$!
    for _ in $(seq 100); do [ -s "$WORK/port" ] && break; sleep 0.1; done
    T="127.0.0.1:$(cat "$WORK/port")"
    "$C" --target "$T" bench --requests 50 --concurrency 1 --json >/dev/null
    "$C" --target "$T" bench --requests 500 --concurrency 1 --json >"$WORK/c1.json"
    "$C" --target "$T" bench --requests 1500 --concurrency 4 --json >"$WORK/c4.json"
    rank=$("$C" --target "$T" --deadline-ms 60000 rank --random 256 --seed "$round" | grep -o 'ranked in [0-9.]* ms')
    [ "$(field "$WORK/c1.json" 'd["errors"] + 0')" = 0 ] && [ "$(field "$WORK/c4.json" 'd["errors"] + 0')" = 0 ]
    echo "round $round $who ($dir): concurrency 1 p50 $(field "$WORK/c1.json" '"%.2f" % d["p50_ms"]') ms p99 $(field "$WORK/c1.json" '"%.2f" % d["p99_ms"]') ms $(field "$WORK/c1.json" '"%.0f" % d["qps"]')/s; concurrency 4 $(field "$WORK/c4.json" '"%.0f" % d["qps"]')/s; rank 256: $rank"
    kill -TERM "$PID"
    wait "$PID"
    PID=""
  done
done
