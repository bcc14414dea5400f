# The shell tests' shared helpers (tests/cli_test.sh, tests/serving_cli_test.sh,
# tests/container/run.sh, tests/slurm/run.sh): counters, checks and the summary.
# Source it after setting WORK (expect_error writes there); json uses PY (default /usr/bin/python3).
passed=0
failed=0
pass() { passed=$((passed + 1)); echo "PASS $1"; }
fail() { failed=$((failed + 1)); echo "FAIL $1"; }
# check NAME COMMAND...: passes when the command succeeds
check() { local name="$1"; shift; if "$@"; then pass "$name"; else fail "$name"; fi; }
# json FILE EXPR: evaluates a Python expression over the parsed object `d`
json() { "${PY:-/usr/bin/python3}" -c "import json,sys; d=json.load(open(sys.argv[1])); print($2)" "$1"; }
# expect_error NAME WANT_CODE WANT_TEXT COMMAND...: the command fails with that code and says WANT_TEXT
expect_error() {
  local name="$1" code="$2" text="$3"; shift 3
  "$@" >"$WORK/out" 2>"$WORK/err"
  local got=$?
  if [ "$got" -eq "$code" ] && grep -q -- "$text" "$WORK/err"; then pass "$name"; else
    fail "$name (exit $got, stderr: $(head -c 300 "$WORK/err"))"; fi
}
# summary: prints the counts; fails when a check failed
summary() { echo "$passed passed, $failed failed"; [ "$failed" -eq 0 ]; }
