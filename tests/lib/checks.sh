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
# Every command's exit status counts. A command that fails outside a check (check, expect_error,
# an if or a ||) is a failed check, named by its line: a test whose commands may fail unseen is a
# test that cannot fail (issue 11: `simulate --trajectory` exited 130 under a green suite). A
# command expected to fail is written `cmd || code=$?` and its code checked. Pipelines fail when
# any of their commands does.
set -o pipefail
trap 'fail "line $LINENO: exit status $? of: $BASH_COMMAND"' ERR
# summary: prints the counts and ends the test: exit 0, or 1 when a check failed (the last line
# of every test)
summary() {
  echo "$passed passed, $failed failed"
  if [ "$failed" -eq 0 ]; then exit 0; fi
  exit 1
}
