#!/usr/bin/env bash
# Soak test of astroconv-server: one server under a mix of load for SECONDS (default 60) from
# several client processes:
#   - astroconv-client bench (valid Predicts, concurrency 2) and astroconv-client rank, in loops;
#   - scripts/soak_worker.py valid: Predicts and RankAssignments whose answers are checked (each
#     robot once, the rate the mean probability, the same bits for the same assignment and bundle);
#   - scripts/soak_worker.py bad: bodies that are not messages, invalid assignments, over-long
#     labels, over-size messages, cancelled calls and calls whose deadline passes;
#   - a reload every 2 s (SIGHUP and the file watch), alternating two bundles.
# Every second it samples the server's resident memory, threads and open file descriptors. It
# fails on any wrong answer, any crash, any libprotobuf line outside the log format, or growth
# after the warm-up (the first quarter of the run), the rest split in thirds: the last third's
# low-water memory (its least sample: what the server returns to between requests) may exceed the
# middle third's by at most 10 % + 4 MiB, its peak memory by 25 % + 16 MiB (over-size requests
# come and go), its peak threads by 2 and descriptors by 4. (Not the median: with 20 MB
# requests in flight in some samples and not others, the resident memory swings 36-58 MB from
# one second to the next, and a third's median of 15 samples moved 40 -> 54 MB with a floor
# steady at 36-37 MB.)
# Usage: scripts/soak.sh [SECONDS]   (after scripts/build.sh; CI runs it for 60 s)
# Environment: SOAK_BIN (default build/bin), SOAK_KEEP=1 keeps the work directory (samples.csv,
# server.log) and prints where.
set -uo pipefail
cd "$(dirname "$0")/.."
SECONDS_TOTAL="${1:-60}"
[[ "$SECONDS_TOTAL" =~ ^[0-9]+$ ]] && [ "$SECONDS_TOTAL" -ge 20 ] || { echo "usage: scripts/soak.sh [SECONDS >= 20]" >&2; exit 2; }
BIN="${SOAK_BIN:-build/bin}"
PY=/usr/bin/python3
for b in astroconv astroconv-server astroconv-client; do
  [ -x "$BIN/$b" ] || { echo "soak: $BIN/$b not built (bash scripts/build.sh)" >&2; exit 1; }
done
WORK=$(mktemp -d /tmp/astroconv-soak-XXXXXX)
SERVER_PID=""
CLIENTS=()
cleanup() {
  for p in "${CLIENTS[@]}"; do kill "$p" 2>/dev/null || true; done
  [ -n "$SERVER_PID" ] && kill -9 "$SERVER_PID" 2>/dev/null
  if [ "${SOAK_KEEP:-0}" = 1 ]; then echo "soak: kept $WORK"; else rm -rf "$WORK"; fi
}
trap cleanup EXIT
# shellcheck source=../tests/lib/checks.sh
. tests/lib/checks.sh
echo "soak: $SECONDS_TOTAL s on $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), $(nproc) cores"

# Two bundles of the 487-robot layout (different runs, so different ids).
quiet() { "$@" >/dev/null; }
for k in a b; do
  seed=$([ $k = a ] && echo 41 || echo 42)
  check "simulate bundle $k's runs" quiet "$BIN/astroconv" simulate --runs 60 --seed "$seed" --out "$WORK/$k.h5" --quiet
  check "train bundle $k" quiet "$BIN/astroconv" train --data "$WORK/$k.h5" --out "$WORK/$k.bundle" --quiet
done
id_of() { "$BIN/astroconv" bundle inspect "$1" --json | "$PY" -c "import json,sys; print(json.load(sys.stdin)['checksum'])"; }
ID_A=$(id_of "$WORK/a.bundle")
ID_B=$(id_of "$WORK/b.bundle")
cp "$WORK/a.bundle" "$WORK/live.bundle"

MPORT=$((20000 + RANDOM % 20000))
"$BIN/astroconv-server" --models "$WORK/live.bundle" --listen 127.0.0.1:0 --port-file "$WORK/port" \
  --metrics-listen "127.0.0.1:$MPORT" --log-format json --watch-interval 0.5 >"$WORK/server.log" 2>&1 &
SERVER_PID=$!
for _ in $(seq 100); do [ -s "$WORK/port" ] && break; sleep 0.1; done
check "server started" [ -s "$WORK/port" ]
T="127.0.0.1:$(cat "$WORK/port")"
END=$(( $(date +%s) + SECONDS_TOTAL ))

# The clients. Each loop is bounded by END (and by timeout, should a call hang).
export PYTHONPATH="$BIN/../python:client/python"
# client_loop NAME EXPECT EXPR ARGS...: astroconv-client ARGS --seed k --json (k = 1, 2, ...) until
# the end; EXPR over each answer `d` must print EXPECT.
client_loop() {
  local name="$1" expect="$2" expr="$3" n=0
  shift 3
  while [ "$(date +%s)" -lt "$END" ]; do
    timeout 60 "$BIN/astroconv-client" --target "$T" "$@" --seed $((n + 1)) --json >"$WORK/$name.json" || return 1
    [ "$("$PY" -c "import json,sys; d=json.load(open(sys.argv[1])); print($expr)" "$WORK/$name.json")" = "$expect" ] ||
      { echo "soak: $name answered $(head -c 300 "$WORK/$name.json")"; return 1; }
    n=$((n + 1))
  done
  echo "$n" >"$WORK/$name.count"
}
reload_loop() {
  local n=0
  while [ "$(date +%s)" -lt "$((END - 2))" ]; do
    sleep 2
    if [ $((n % 2)) -eq 0 ]; then cp "$WORK/b.bundle" "$WORK/live.tmp"; else cp "$WORK/a.bundle" "$WORK/live.tmp"; fi
    mv "$WORK/live.tmp" "$WORK/live.bundle"
    [ $((n % 4)) -lt 2 ] && { kill -HUP "$SERVER_PID" || return 1; }  # else the file watch sees it
    n=$((n + 1))
  done
  echo "$n" >"$WORK/reload.count"
}
worker() { timeout $((SECONDS_TOTAL + 60)) "$PY" scripts/soak_worker.py "$@" --target "$T" --seconds "$SECONDS_TOTAL"; }
client_loop bench 0 'd["errors"]' bench --requests 200 --concurrency 2 >"$WORK/bench.out" 2>&1 & CLIENTS+=($!)
client_loop rank "16 4" 'd["candidates"], len(d["ranked"])' rank --random 16 --top 4 >"$WORK/rank.out" 2>&1 & CLIENTS+=($!)
reload_loop >"$WORK/reload.out" 2>&1 & CLIENTS+=($!)
worker valid --seed 1 --bundle-ids "$ID_A,$ID_B" >"$WORK/valid.out" 2>&1 & CLIENTS+=($!)
worker bad --seed 2 >"$WORK/bad.out" 2>&1 & CLIENTS+=($!)
NAMES=(bench rank reload valid bad)

# Sample the server every second.
echo "t_s,rss_kb,threads,fds" >"$WORK/samples.csv"
START=$(date +%s)
while [ "$(date +%s)" -lt "$END" ]; do
  t=$(( $(date +%s) - START ))
  kill -0 "$SERVER_PID" 2>/dev/null || break
  rss=$(awk '/^VmRSS/ {print $2}' "/proc/$SERVER_PID/status")
  thr=$(awk '/^Threads/ {print $2}' "/proc/$SERVER_PID/status")
  fds=$(find "/proc/$SERVER_PID/fd" -mindepth 1 -maxdepth 1 | wc -l)
  echo "$t,$rss,$thr,$fds" >>"$WORK/samples.csv"
  sleep 1
done
check "the server ran the whole soak" kill -0 "$SERVER_PID"
for k in "${!CLIENTS[@]}"; do
  code=0
  wait "${CLIENTS[$k]}" || code=$?
  check "client ${NAMES[$k]} ended with no wrong answer (exit $code)" [ "$code" -eq 0 ]
  [ "$code" -eq 0 ] || tail -5 "$WORK/${NAMES[$k]}.out"
done
CLIENTS=()
check "the valid worker checked answers" grep -q '"predict"' "$WORK/valid.out"
check "the bad worker made each kind of bad call" "$PY" -c "
import json, sys
d = json.loads(open(sys.argv[1]).read().strip().splitlines()[-1])
sys.exit(0 if all(d[k] > 0 for k in ['bad_body', 'invalid', 'oversize', 'cancelled', 'expired']) else 1)" "$WORK/bad.out"
curl -s "127.0.0.1:$MPORT/metrics" >"$WORK/metrics.txt"
check "metrics: reloads succeeded, none failed" "$PY" -c "
import re, sys
m = dict(re.findall(r'^astroconv_bundle_reloads_total\{result=\"(\w+)\"\} (\S+)', open(sys.argv[1]).read(), re.M))
sys.exit(0 if float(m.get('ok', 0)) > 0 and float(m.get('failed', 0)) == 0 else 1)" "$WORK/metrics.txt"
check "no libprotobuf line outside the log format" bash -c "! grep -q 'libprotobuf ERROR' '$WORK/server.log'"
check "every log line is one JSON object" "$PY" -c "
import json, sys
for line in open(sys.argv[1]):
    d = json.loads(line); assert 'msg' in d
" "$WORK/server.log"

# Growth after the warm-up: the last third against the middle third.
"$PY" - "$WORK/samples.csv" "$SECONDS_TOTAL" >"$WORK/growth.txt" <<'PYEOF'
import csv, sys
rows = [{k: int(v) for k, v in r.items()} for r in csv.DictReader(open(sys.argv[1]))]
total = int(sys.argv[2])
warm = total // 4
after = [r for r in rows if r["t_s"] >= warm]
third = max(1, len(after) // 3)
mid, last = after[third:2 * third], after[2 * third:]
def peak(rs, k): return max(r[k] for r in rs)
def floor(rs, k): return min(r[k] for r in rs)
ok = True
lines = []
# (measure, statistic, relative and absolute slack): memory swings with the over-size requests in
# flight (20 MB each), so its floor must not grow (a leak raises it) and its peak only within a
# wider margin.
for k, stat, name, slack_rel, slack_abs in [("rss_kb", floor, "floor", 0.10, 4096), ("rss_kb", peak, "peak", 0.25, 16384),
                                            ("threads", peak, "peak", 0.0, 2), ("fds", peak, "peak", 0.0, 4)]:
    a, b = stat(mid, k), stat(last, k)
    limit = a * (1 + slack_rel) + slack_abs
    good = b <= limit
    ok &= good
    lines.append("%s %s: warm-up %d, middle third %d, last third %d (limit %d) %s" %
                 (k, name, stat(rows[:max(1, warm)], k), a, b, limit, "ok" if good else "GROWTH"))
print("\n".join(lines))
sys.exit(0 if ok else 1)
PYEOF
growth=$?
cat "$WORK/growth.txt"
check "no growth after the warm-up plateau" [ "$growth" -eq 0 ]

# A graceful stop with the soak's connections gone.
kill -TERM "$SERVER_PID"
code=0
wait "$SERVER_PID" || code=$?
SERVER_PID=""
check "SIGTERM after the soak exits 0 (got $code)" [ "$code" -eq 0 ]
grep -h '^{' "$WORK/valid.out" "$WORK/bad.out" || true  # the workers' counts, for the record
echo "soak: bench rounds $(cat "$WORK/bench.count" 2>/dev/null || echo 0), rank calls $(cat "$WORK/rank.count" 2>/dev/null || echo 0), reloads $(cat "$WORK/reload.count" 2>/dev/null || echo 0)"
summary
