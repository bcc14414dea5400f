#!/usr/bin/env bash
# Builds the libFuzzer targets with clang, AddressSanitizer and UndefinedBehaviorSanitizer into
# build-fuzz/, seeds them (a tiny valid bundle; valid and broken requests), and runs each for
# FUZZ_SECONDS (default 30). Fails on any crash, leak or undefined behaviour; the reproducer is
# left in build-fuzz/ (crash-*). CI runs it after the test suite.
set -euo pipefail
cd "$(dirname "$0")/.."
SECONDS_EACH="${FUZZ_SECONDS:-30}"
cmake -S . -B build-fuzz -G Ninja -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ \
  -DCMAKE_BUILD_TYPE=RelWithDebInfo -DASTROCONV_FUZZ=ON -DASTROCONV_BUILD_TESTS=OFF \
  -DASTROCONV_BUILD_BENCHMARKS=OFF >/dev/null
cmake --build build-fuzz --target validation_fuzzer bundle_fuzzer astroconv astroconv_python_stubs
F=build-fuzz
rm -rf "$F/corpus" && mkdir -p "$F/corpus/bundle" "$F/corpus/validation"
# Seeds: a 7-robot bundle trained on 12 runs (and a student of it), and requests for the
# 19-robot layout the validation fuzzer uses (valid, one robot off, NaN), as serialized protobuf.
ASAN_OPTIONS=detect_leaks=0 "$F/bin/astroconv" simulate --robots 7 --runs 12 --seed 3 --out "$F/seed.h5" --overwrite --quiet >/dev/null
ASAN_OPTIONS=detect_leaks=0 "$F/bin/astroconv" train --data "$F/seed.h5" --out "$F/corpus/bundle/seed.bundle" --quiet >/dev/null
# And a bundle of no support vectors and no stored runs (a student whose tube holds every
# teacher value): the evaluator once read past its empty arrays for it (31c3e95).
ASAN_OPTIONS=detect_leaks=0 "$F/bin/astroconv" simulate --robots 7 --runs 12 --seed 4 --out "$F/seed2.h5" --overwrite --quiet >/dev/null
ASAN_OPTIONS=detect_leaks=0 "$F/bin/astroconv" train --data "$F/seed2.h5" --teacher "$F/corpus/bundle/seed.bundle" --teacher-epsilon 5 --out "$F/corpus/bundle/flat.bundle" --quiet >/dev/null
ASAN_OPTIONS=detect_leaks=0 "$F/bin/astroconv" layout --robots 19 --csv "$F/layout19.csv" >/dev/null
/usr/bin/python3 - "$F" <<'PY'
import csv, math, sys
sys.path.insert(0, sys.argv[1] + "/python")
from astroconv.v1 import convergence_pb2 as pb
d = sys.argv[1]
bases = [(int(r["robot_id"]), float(r["x_mm"]), float(r["y_mm"])) for r in csv.DictReader(open(d + "/layout19.csv"))]
def req(edit=None, parity=pb.PARITY_CLOCKWISE):
    r = pb.PredictRequest(min_convergence_rate=0.5)
    for i, x, y in bases:
        r.assignment.targets.add(robot_id=i, x_mm=x + 12.0 * math.cos(i), y_mm=y + 12.0 * math.sin(i), parity=parity)
    if edit: edit(r)
    return r
seeds = {"valid": req(), "far": req(lambda r: setattr(r.assignment.targets[3], "x_mm", 1e9)),
         "nan": req(lambda r: setattr(r.assignment.targets[5], "y_mm", float("nan"))),
         "dup": req(lambda r: setattr(r.assignment.targets[2], "robot_id", 1))}
for name, r in seeds.items():
    for flag in (b"\x00", b"\x01"):
        open(f"{d}/corpus/validation/{name}-{flag[0]}", "wb").write(flag + r.SerializeToString())
    rank = pb.RankRequest(candidates=[r.assignment, r.assignment], top_k=1)
    open(f"{d}/corpus/validation/rank-{name}", "wb").write(b"\x01" + rank.SerializeToString())
# OptimizeAssignment: a field of one target a robot (12 mm from its base), with and without the
# initial assignment that puts every robot on its own (clear of its neighbours' by construction of
# the valid Predict seed above: the same positions).
opt = pb.OptimizeRequest(budget_ms=10, seed=1)
for i, x, y in bases:
    opt.field.add(target_id=100 + i, x_mm=x + 12.0 * math.cos(i), y_mm=y + 12.0 * math.sin(i), priority=1 + i % 3)
open(f"{d}/corpus/validation/optimize-field", "wb").write(b"\x00" + opt.SerializeToString())
for i, x, y in bases:
    opt.initial.robots.add(robot_id=i, x_mm=x + 12.0 * math.cos(i), y_mm=y + 12.0 * math.sin(i), parity=pb.PARITY_CLOCKWISE, target_id=100 + i)
open(f"{d}/corpus/validation/optimize-initial", "wb").write(b"\x00" + opt.SerializeToString())
PY
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
(cd "$F" && ./bin/validation_fuzzer -max_total_time="$SECONDS_EACH" -rss_limit_mb=2048 -print_final_stats=1 corpus/validation)
(cd "$F" && ./bin/bundle_fuzzer -max_total_time="$SECONDS_EACH" -max_len=65536 -rss_limit_mb=2048 -print_final_stats=1 corpus/bundle)
echo "fuzz: both targets ran ${SECONDS_EACH} s each without a finding"
