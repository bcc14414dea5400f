#!/usr/bin/env bash
# The calibration table of docs/SIMULATOR.md: mean converged fraction of the simulator on the
# default layout under its default parameters and one change at a time.
# Usage: scripts/calibrate.sh [RUNS]   (default 500 runs a setting; about 30 s each on 2 cores)
set -euo pipefail
cd "$(dirname "$0")/.."
RUNS="${1:-500}"
BIN=build/bin/astroconv
row() {
  local label="$1"; shift
  "$BIN" simulate --runs "$RUNS" --seed 1001 --quiet --json "$@" | /usr/bin/python3 -c '
import json, sys
d = json.load(sys.stdin)
print("| %s | %d | %.4f | %s | %d | %.3f |" % (sys.argv[1], d["runs"], d["mean_convergence"],
      d["stop_reasons"], d["collisions"], d["non_converged_progressing_share"]))' "$label"
}
echo "| setting | runs | mean converged fraction | stop reasons | collisions | progressing share |"
echo "| --- | --- | --- | --- | --- | --- |"
row "default (constrained)"
row "generalized" --scenario generalized
row "constrained, parity 1" --parity 1
row "deadlock window 100" --deadlock-window 100
row "deadlock window 400" --deadlock-window 400
row "no yielding (arrived attraction 1)" --arrived-attraction 1
row "no repulsion (gain 0)" --repulsion-gain 0
row "repulsion range 0.5 mm" --repulsion-range-mm 0.5
row "buffer 1.5 mm" --buffer-mm 1.5
row "buffer 2.5 mm" --buffer-mm 2.5
row "no decollision of targets" --no-decollide
