#!/usr/bin/env bash
# The learning curve of issue 14: bundles trained on the first N runs of a dataset, each scored on
# held-out runs of another seed as the server would predict them (astroconv bundle score): the
# swarm rate's r and r², its MAE against a constant, the selection gains and the per-robot BA
# (over all robots: the population-weighted figure), against N. Whether data or features limit
# the predictions is read off the curve.
#
# Usage: scripts/learning-curve.sh TRAIN.h5 HELDOUT.h5 OUTDIR N1,N2,... [train flags...]
#   e.g. scripts/learning-curve.sh data/constrained-10100.h5 data/constrained-heldout-1000.h5 \
#          reports/curve 1000,3000,10100 --hyper models/constrained-case1.csv
# Writes OUTDIR/curve-N.bundle and curve-N.json per point, and OUTDIR/curve.json (all points),
# curve.md (the table) and curve.png (r, r² and BA against N). A point whose bundle exists is
# scored again, not retrained (a stopped curve resumes). Needs a build (scripts/build.sh).
set -euo pipefail
[ $# -ge 4 ] || { echo "usage: scripts/learning-curve.sh TRAIN.h5 HELDOUT.h5 OUTDIR N1,N2,... [train flags...]" >&2; exit 2; }
TRAIN=$1 HELDOUT=$2 OUT=$3 POINTS=$4
shift 4
BIN="${ASTROCONV_BIN:-$(cd "$(dirname "$0")/.." && pwd)/build/bin}/astroconv"
[ -x "$BIN" ] || { echo "learning-curve: $BIN not found: build first (scripts/build.sh)" >&2; exit 2; }
[ -f "$TRAIN" ] || { echo "learning-curve: no dataset $TRAIN" >&2; exit 2; }
[ -f "$HELDOUT" ] || { echo "learning-curve: no dataset $HELDOUT" >&2; exit 2; }
mkdir -p "$OUT"
IFS=, read -r -a NS <<<"$POINTS"
for n in "${NS[@]}"; do
  [[ "$n" =~ ^[0-9]+$ ]] || { echo "learning-curve: '$n' is not a run count" >&2; exit 2; }
  if [ ! -f "$OUT/curve-$n.bundle" ]; then
    "$BIN" train --data "$TRAIN" --first-runs "$n" --out "$OUT/curve-$n.bundle.tmp" --quiet "$@" >"$OUT/train-$n.log"
    mv "$OUT/curve-$n.bundle.tmp" "$OUT/curve-$n.bundle"
  fi
  "$BIN" bundle score "$OUT/curve-$n.bundle" --data "$HELDOUT" --json >"$OUT/curve-$n.json"
  echo "learning-curve: $n runs: $(python3 -c "import json,sys; d=json.load(open(sys.argv[1])); print('r %.3f, BA %.3f' % (d['rate_r'], d['ba_population_weighted']))" "$OUT/curve-$n.json")"
done
/usr/bin/python3 - "$OUT" "$TRAIN" "$HELDOUT" "${NS[@]}" <<'PYEOF'
import json, os, sys
out, train, heldout, ns = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4:]
points = []
for n in ns:
    d = json.load(open(os.path.join(out, "curve-%s.json" % n)))
    d["first_runs"] = int(n)
    points.append(d)
json.dump({"training_data": train, "heldout_data": heldout, "points": points},
          open(os.path.join(out, "curve.json"), "w"), indent=1)
rows = ["| training runs (first N) | support vectors | r | r² | MAE / constant (pp) | selection / oracle (pp) | BA (all robots) | AUC |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |"]
for d in points:
    rows.append("| %d | %d | %.3f | %.3f | %.2f / %.2f | %.2f / %.2f | %.3f | %.3f |" % (
        d["first_runs"], d["support_vectors"], d["rate_r"], d["rate_r2"], d["rate_mae_pp"],
        d["rate_mae_constant_pp"], d["selection_gain_pp"], d["oracle_gain_pp"],
        d["ba_population_weighted"], d["auc"]))
with open(os.path.join(out, "curve.md"), "w") as f:
    f.write("# Learning curve\n\nTrained on the first N runs of `%s` (90 %% training, 10 %% "
            "calibration), scored on the %d held-out runs of `%s` with the serving evaluator "
            "(`astroconv bundle score`).\n\n%s\n" % (train, points[0]["runs"], heldout,
                                                      "\n".join(rows)))
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
fig, ax = plt.subplots(figsize=(6, 4))
x = [d["first_runs"] for d in points]
ax.plot(x, [d["rate_r"] for d in points], "o-", label="swarm rate r")
ax.plot(x, [d["rate_r2"] for d in points], "s-", label="swarm rate r²")
ax.plot(x, [d["ba_population_weighted"] for d in points], "^-", label="per-robot BA (all robots)")
if len(x) > 1:
    ax.set_xscale("log")
ax.set_xlabel("training runs")
ax.set_ylim(0, 1)
ax.grid(alpha=0.3)
ax.legend(fontsize=8)
ax.set_title("learning curve: %d held-out runs" % points[0]["runs"], fontsize=10)
fig.tight_layout()
fig.savefig(os.path.join(out, "curve.png"), dpi=100)
PYEOF
echo "learning-curve: $OUT/curve.md, $OUT/curve.json, $OUT/curve.png"
