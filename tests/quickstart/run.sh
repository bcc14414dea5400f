#!/usr/bin/env bash
# The README's first command as a user runs it (bash scripts/quickstart.sh): it must exit 0 with
# the server running in the background on the default bundle, print a sample query and say how
# to stop the server; stopping it that way must work. On a fresh clone it simulates and trains
# the default (~2 min); rerun, it reuses them. CI runs it last (.ci/run).
set -uo pipefail
cd "$(dirname "$0")/../.."
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
# shellcheck source=../lib/checks.sh
source tests/lib/checks.sh
LISTEN=127.0.0.1:50071  # not the default, so that a server a user left running is not touched
ASTROCONV_LISTEN=$LISTEN bash scripts/quickstart.sh >"$WORK/out" 2>&1
rc=$?
check "quickstart exits 0 (got $rc)" test "$rc" -eq 0
check "the default bundle's held-out swarm-rate r is printed (issue 14 §3)" grep -q "^swarm rate: r 0\.[0-9]* (r2 0\.[0-9]*), MAE" "$WORK/out"
check "a sample query's swarm rate is printed" grep -q "^predicted swarm convergence rate 0\.[0-9]*: [0-9]* of 487 robots" "$WORK/out"
check "the first 10 robots' rows are printed" test "$(grep -cE '^ +[0-9]+ +-?[0-9.]+ +-?[0-9.]+ +(yes|no) ' "$WORK/out")" -eq 10
check "it says how to stop the server" grep -qF 'Stop the server: kill "$(cat build/astroconv-server.pid)"' "$WORK/out"
pid=$(cat build/astroconv-server.pid 2>/dev/null)
check "the server is running in the background" kill -0 "$pid"
check "the server answers on $LISTEN" build/bin/astroconv-client --target "$LISTEN" health
kill "$pid" 2>/dev/null
for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
check "the documented kill stops it" bash -c "! kill -0 $pid 2>/dev/null"
if [ "$failed" -gt 0 ]; then echo "--- quickstart output:"; cat "$WORK/out"; fi
summary
