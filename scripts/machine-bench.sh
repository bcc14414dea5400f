#!/usr/bin/env bash
# Issue 15's rows for the machine this runs on, as docs/BENCHMARKS.md's per-machine tables
# record them: the CPU model, cores and instruction sets first, then each figure as the median
# of REPETITIONS runs of the same commands the table names (the evaluator and libsvm in one
# benchmark run, so their ratio is of the same minutes). Prints a markdown table; exits non-zero
# if any command fails, a benchmark is missing from its output, or the client bench reports errors.
# Usage: scripts/machine-bench.sh BUNDLE [REPETITIONS (default 5)]
#   after bash scripts/build.sh; e.g. scripts/machine-bench.sh models/default.bundle
#   (ASTROCONV_BIN=DIR takes the programs from DIR instead of build/bin; about a minute a
#   repetition on 2 cores)
set -euo pipefail
[ $# -ge 1 ] && [ $# -le 2 ] || { echo "usage: scripts/machine-bench.sh BUNDLE [REPETITIONS]" >&2; exit 2; }
BUNDLE=$1 REPS=${2:-5}
[ -f "$BUNDLE" ] || { echo "machine-bench: no bundle at $BUNDLE" >&2; exit 2; }
[[ "$REPS" =~ ^[1-9][0-9]?$ ]] || { echo "machine-bench: REPETITIONS must be 1-99, not '$REPS'" >&2; exit 2; }
BIN="${ASTROCONV_BIN:-$(cd "$(dirname "$0")/.." && pwd)/build/bin}"
for b in evaluator_benchmark simulator_benchmark astroconv astroconv-server astroconv-client; do
  [ -x "$BIN/$b" ] || { echo "machine-bench: $BIN/$b is missing (bash scripts/build.sh)" >&2; exit 2; }
done
WORK=$(mktemp -d)
PID=""
trap '[ -n "$PID" ] && kill -9 "$PID" 2>/dev/null; rm -rf "$WORK"' EXIT

# The median real time (ms) of benchmark NAME's repetitions in Google Benchmark JSON file F
# (skipped ones left out: none at all is an error).
median() {
  /usr/bin/python3 - "$1" "$2" <<'EOF'
import json, statistics, sys
runs = [b for b in json.load(open(sys.argv[1]))["benchmarks"]
        if b.get("run_type") == "iteration" and b["run_name"] == sys.argv[2]
        and not b.get("error_occurred")]
if not runs:
    sys.exit(f"machine-bench: no '{sys.argv[2]}' in {sys.argv[1]}")
scale = {"ns": 1e-6, "us": 1e-3, "ms": 1.0, "s": 1e3}
print(statistics.median(b["real_time"] * scale[b["time_unit"]] for b in runs))
EOF
}
field() { /usr/bin/python3 -c "import json,sys; d=json.load(open(sys.argv[1])); print($2)" "$1"; }
# The median of the numbers given.
med() { /usr/bin/python3 -c "import statistics,sys; print(statistics.median(map(float, sys.argv[1:])))" "$@"; }

flags=$(grep -m1 '^flags' /proc/cpuinfo || true)
isa="SSE2"
[[ " $flags " == *" avx2 "* && " $flags " == *" fma "* ]] && isa="AVX2+FMA"
has512=0
[[ " $flags " == *" avx512f "* ]] && { isa="AVX-512"; has512=1; }
cpu=$( (grep -m1 'model name' /proc/cpuinfo || echo ': unknown CPU') | cut -d: -f2 | xargs)
family=$( (grep -m1 'cpu family' /proc/cpuinfo || echo ': ?') | cut -d: -f2 | xargs)
model=$( (grep -m1 '^model[[:space:]]*:' /proc/cpuinfo || echo ': ?') | cut -d: -f2 | xargs)
echo "machine-bench: $cpu (family $family model $model), $(nproc) cores, $isa; bundle $BUNDLE; medians of $REPS; commit $(git -C "$(dirname "$0")/.." rev-parse --short HEAD 2>/dev/null || echo unknown); $(date -u +%Y-%m-%dT%H:%MZ)" >&2

common=(--benchmark_repetitions="$REPS" --benchmark_format=json)
ASTROCONV_BENCH_BUNDLE="$BUNDLE" "$BIN/evaluator_benchmark" "${common[@]}" \
  --benchmark_filter='^BM_FastEvaluatorQuery/threads:[12]/|^BM_LibsvmQuery/|^BM_ApproachPairFeatures/' \
  >"$WORK/eval.json" 2>"$WORK/eval.err" || { cat "$WORK/eval.err" >&2; exit 1; }
e1=$(median "$WORK/eval.json" BM_FastEvaluatorQuery/threads:1/min_time:2.000/real_time)
e2=$(median "$WORK/eval.json" BM_FastEvaluatorQuery/threads:2/min_time:2.000/real_time)
lib=$(median "$WORK/eval.json" BM_LibsvmQuery/min_time:3.000)
app="-"  # skipped for a bundle without approach features
if grep -q '"run_name": "BM_ApproachPairFeatures/min_time:2.000",' "$WORK/eval.json" &&
   ! grep -q '"error_message": "the bundle has no approach features"' "$WORK/eval.json"; then
  app=$(median "$WORK/eval.json" BM_ApproachPairFeatures/min_time:2.000)
fi
counter() {  # the first value of counter KEY among the iterations of NAME in F
  /usr/bin/python3 -c "import json,sys; print([b for b in json.load(open(sys.argv[1]))['benchmarks'] if b['run_name'] == sys.argv[2] and sys.argv[3] in b][0][sys.argv[3]])" "$@"
}
svs=$(counter "$WORK/eval.json" BM_FastEvaluatorQuery/threads:1/min_time:2.000/real_time support_vectors)
worst=$(counter "$WORK/eval.json" BM_LibsvmQuery/min_time:3.000 worst_rel_diff)
signs=$(counter "$WORK/eval.json" BM_LibsvmQuery/min_time:3.000 sign_disagreements)
avx2=""
if [ "$has512" = 1 ]; then
  ASTROCONV_EVALUATOR_ISA=avx2 ASTROCONV_BENCH_BUNDLE="$BUNDLE" "$BIN/evaluator_benchmark" "${common[@]}" \
    --benchmark_filter='^BM_FastEvaluatorQuery/threads:1/' >"$WORK/avx2.json" 2>"$WORK/avx2.err" ||
    { cat "$WORK/avx2.err" >&2; exit 1; }
  avx2=$(median "$WORK/avx2.json" BM_FastEvaluatorQuery/threads:1/min_time:2.000/real_time)
fi
"$BIN/simulator_benchmark" "${common[@]}" \
  --benchmark_filter='^BM_SegmentDistance$|^BM_RobotCollisionCheck$|^BM_SimulationRun/487/' \
  >"$WORK/sim.json" 2>"$WORK/sim.err" || { cat "$WORK/sim.err" >&2; exit 1; }
run487=$(median "$WORK/sim.json" BM_SimulationRun/487/iterations:20)
seg=$(median "$WORK/sim.json" BM_SegmentDistance)
col=$(median "$WORK/sim.json" BM_RobotCollisionCheck)

rates=()
for k in $(seq "$REPS"); do
  "$BIN/astroconv" simulate --runs 200 --seed 3 --threads 2 --json --quiet >"$WORK/simulate.json"
  rates+=("$(field "$WORK/simulate.json" 'd["runs_per_second"]')")
done
rate=$(med "${rates[@]}")

"$BIN/astroconv-server" --models "$BUNDLE" --listen 127.0.0.1:0 --port-file "$WORK/port" >"$WORK/server.log" 2>&1 &
PID=$!
for _ in $(seq 300); do [ -s "$WORK/port" ] && break; kill -0 "$PID" 2>/dev/null || break; sleep 0.1; done
[ -s "$WORK/port" ] || { echo "machine-bench: the server did not start:" >&2; cat "$WORK/server.log" >&2; exit 1; }
T="127.0.0.1:$(cat "$WORK/port")"
"$BIN/astroconv-client" --target "$T" bench --requests 50 --concurrency 1 --json >"$WORK/c1.json" ||
  { echo "machine-bench: the warm-up bench failed:" >&2; cat "$WORK/c1.json" >&2; exit 1; }
p50s=() p99s=()
for k in $(seq "$REPS"); do
  "$BIN/astroconv-client" --target "$T" bench --requests 1000 --concurrency 1 --json >"$WORK/c1.json" ||
    { echo "machine-bench: bench failed:" >&2; cat "$WORK/c1.json" >&2; exit 1; }
  [ "$(field "$WORK/c1.json" 'd["errors"]')" = 0 ] || { echo "machine-bench: bench errors:" >&2; cat "$WORK/c1.json" >&2; exit 1; }
  p50s+=("$(field "$WORK/c1.json" 'd["p50_ms"]')")
  p99s+=("$(field "$WORK/c1.json" 'd["p99_ms"]')")
done
kill -TERM "$PID"
wait "$PID"
PID=""

# The table, formatted in one step (a value that is missing or not a number fails the script).
E1=$e1 E2=$e2 LIB=$lib SVS=$svs WORST=$worst SIGNS=$signs AVX2=$avx2 APP=$app RUN487=$run487 \
SEG=$seg COL=$col RATE=$rate P50=$(med "${p50s[@]}") P99=$(med "${p99s[@]}") \
HEAD="$cpu (family $family model $model), $(nproc) cores, $isa" /usr/bin/python3 - <<'EOF'
import os
v = {k: os.environ[k] for k in ("E1", "E2", "LIB", "SVS", "WORST", "SIGNS", "AVX2", "APP", "RUN487",
                                "SEG", "COL", "RATE", "P50", "P99", "HEAD")}
f = {k: float(x) for k, x in v.items() if k not in ("HEAD", "AVX2", "APP")}
avx2 = (f"{float(v['AVX2']) / f['E1']:.2f}x ({float(v['AVX2']):.3f} ms)" if v["AVX2"]
        else "- (no AVX-512)")
rows = [
    ("measure", v["HEAD"]),
    ("---", "---"),
    ("evaluator, 487-robot query, 1 / 2 threads",
     f"{f['E1']:.3f} / {f['E2']:.3f} ms ({f['SVS'] / 1000:.0f} k SVs)"),
    ("two threads' speed-up on one query", f"{f['E1'] / f['E2']:.2f}x"),
    ("AVX2 / AVX-512 loop, one thread", avx2),
    ("against libsvm `svm_predict`, same run",
     f"{f['LIB']:.1f} ms: {f['LIB'] / f['E2']:.1f}x the two-thread query, "
     f"{f['LIB'] / f['E1']:.1f}x the one-thread"),
    ("fast evaluator against libsvm on 16 queries: worst relative difference, sign disagreements",
     f"{f['WORST']:.2g}, {f['SIGNS']:.0f}"),
    ("approach features of one query (`BM_ApproachPairFeatures`)",
     f"{float(v['APP']):.2f} ms" if v["APP"] != "-" else "-"),
    ("`BM_SimulationRun/487`, one core", f"{f['RUN487']:.1f} ms"),
    ("`BM_SegmentDistance` / `BM_RobotCollisionCheck`",
     f"{f['SEG'] * 1e6:.1f} / {f['COL'] * 1e6:.0f} ns"),
    ("`simulate`, 2 threads", f"{f['RATE']:.1f} runs/s"),
    ("end to end, concurrency 1, p50 / p99", f"{f['P50']:.2f} / {f['P99']:.2f} ms"),
]
for a, b in rows:
    print(f"| {a} | {b} |")
EOF
