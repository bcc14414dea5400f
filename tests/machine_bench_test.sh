#!/usr/bin/env bash
# scripts/machine-bench.sh as a user runs it: its errors, and one repetition on a small bundle
# that must print every row of issue 15's table with a figure in it.
# Usage: machine_bench_test.sh BIN_DIR SOURCE_DIR
set -u
BIN="$1"
SRC="$2"
WORK=$(mktemp -d /tmp/astroconv-machine-bench-XXXXXX)
trap 'rm -rf "$WORK"' EXIT
. "$SRC/tests/lib/checks.sh"
export ASTROCONV_BIN="$BIN"
MB="$SRC/scripts/machine-bench.sh"

expect_error "no bundle named" 2 "usage: scripts/machine-bench.sh BUNDLE" bash "$MB"
expect_error "a missing bundle" 2 "no bundle at $WORK/none.bundle" bash "$MB" "$WORK/none.bundle"
"$BIN/astroconv" simulate --runs 40 --seed 5 --out "$WORK/a.h5" --quiet >/dev/null
"$BIN/astroconv" train --data "$WORK/a.h5" --out "$WORK/a.bundle" --quiet >/dev/null
expect_error "bad repetitions" 2 "REPETITIONS must be 1-99, not 'x'" bash "$MB" "$WORK/a.bundle" x
ASTROCONV_BIN="$WORK/nowhere" expect_error "programs not built" 2 "nowhere/evaluator_benchmark is missing" bash "$MB" "$WORK/a.bundle"

bash "$MB" "$WORK/a.bundle" 1 >"$WORK/table.md" 2>"$WORK/stderr"
cat "$WORK/stderr" "$WORK/table.md"
check "the machine line names the CPU and the bundle" grep -q "machine-bench: .*cores.*bundle $WORK/a.bundle; medians of 1" "$WORK/stderr"
check "a header, a rule and 10 rows" [ "$(wc -l <"$WORK/table.md")" = 12 ]
check "the header names the CPU model" grep -q "^| measure | $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs) " "$WORK/table.md"
# Every row but the features' (this bundle has none), the exactness row (checked below) and,
# without AVX-512, the AVX2 ratio has a positive figure.
rows=$(tail -n +3 "$WORK/table.md" | grep -v "BM_ApproachPairFeatures\|no AVX-512\|sign disagreements")
while IFS= read -r row; do
  check "a figure in: $row" grep -qE '\| [^|]*[1-9][^|]* \|$' <<<"$row"
done <<<"$rows"
check "the features' row says they are not in the bundle" grep -q 'BM_ApproachPairFeatures`) | - |' "$WORK/table.md"
check "the fast evaluator agrees with libsvm's signs" grep -q "sign disagreements | [0-9.e-]*, 0 |" "$WORK/table.md"
summary
