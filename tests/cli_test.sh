#!/usr/bin/env bash
# End-to-end tests of the astroconv program, run as a user would: flags, JSON and text outputs,
# files, exit codes, interruption and resume. Usage: cli_test.sh BIN_DIR SOURCE_DIR
set -u
BIN="$1/astroconv"
SRC="$2"
WORK=$(mktemp -d /tmp/astroconv-cli-XXXXXX)
trap 'rm -rf "$WORK"' EXIT
PY=/usr/bin/python3
. "$SRC/tests/lib/checks.sh"
quiet() { "$@" >/dev/null; }

# ---- layout
"$BIN" layout --json >"$WORK/layout.json"
check "layout json" [ "$(json "$WORK/layout.json" 'd["robots"], d["fiducials"], d["neighbourhood_types"], d["pitch_mm"], d["alpha_len_mm"], d["beta_len_mm"], d["collision_buffer_mm"]')" = "487 0 {'3': 26, '4': 32, '5': 20, '6': 409} 22.4 7.4 15 2" ]
"$BIN" layout --csv "$WORK/robots.csv" >/dev/null
check "layout csv rows" [ "$(wc -l <"$WORK/robots.csv")" -eq 488 ]
check "layout csv header" [ "$(head -1 "$WORK/robots.csv")" = "robot_id,x_mm,y_mm,neighbours" ]
check "layout csv neighbours" grep -q '^0,0.000000,0.000000,1;2;3;4;5;6$' "$WORK/robots.csv"
check "layout fiducial csv" [ "$(cat "$WORK/robots.fiducials.csv")" = "fiducial_id,x_mm,y_mm" ]
WOK="$SRC/../shared/data/sdss-v-wok"
if [ -f "$WOK/positionerTable.csv" ]; then
  "$BIN" layout --layout sdss-v-apo --wok-dir "$WOK" --json --csv "$WORK/apo.csv" >"$WORK/apo.json"
  check "layout sdss-v-apo" [ "$(json "$WORK/apo.json" 'd["robots"], d["fiducials"], d["neighbourhood_types"]')" = "500 60 {'3': 18, '4': 80, '5': 230, '6': 172}" ]
  check "layout sdss-v-apo fiducial csv" [ "$(wc -l <"$WORK/apo.fiducials.csv")" -eq 61 ]
  # The real-wok recipe (issue 16 §2), in a copy of the tree so that nothing is written into the
  # source: its bundle is the APO wok's, trained on the tables WOK_DIR names.
  mkdir -p "$WORK/tree/models" "$WORK/tree/build"
  cp -r "$SRC/scripts" "$WORK/tree/scripts"
  cp "$SRC"/models/*.recipe "$SRC"/models/*.csv "$WORK/tree/models/"
  ln -s "$(cd "$(dirname "$BIN")" && pwd)" "$WORK/tree/build/bin"
  RUNS=12 WOK_DIR="$WOK" bash "$WORK/tree/scripts/make-bundle.sh" sdss-v-apo >"$WORK/apo-recipe.txt" 2>&1
  check "the sdss-v-apo recipe makes a bundle of the real wok" grep -q "layout sdss-v-apo, constrained scenario, 500 robots" "$WORK/apo-recipe.txt"
  check "the apo bundle names its robots (positionerTable.csv's first row)" grep -q "robot 0: positioner 1004, hole R-13C1); 60 fiducials" "$WORK/apo-recipe.txt"
  check "bundle inspect --json counts the names" [ "$(json <("$BIN" bundle inspect "$WORK/tree/models/sdss-v-apo.bundle" --json) 'd["named_robots"], d["fiducials"]')" = "500 60" ]
  expect_error "train of an apo dataset needs --wok-dir" 2 "give --wok-dir DIR" "$BIN" train --data "$WORK/tree/data/sdss-v-apo.h5" --out "$WORK/x.bundle" --quiet
  expect_error "the sdss-v-apo recipe needs WOK_DIR" 2 "set WOK_DIR" env -u WOK_DIR RUNS=12 bash "$WORK/tree/scripts/make-bundle.sh" sdss-v-apo
  expect_error "make-bundle: unknown recipe" 2 "no recipe" bash "$WORK/tree/scripts/make-bundle.sh" nonesuch
fi
# A distilled recipe (issue 14, distilled.recipe): its teacher's recipe is made first, then the student from runs
# after the teacher's, scored on held-out runs (RUNS and HELDOUT_RUNS shrink it for a test).
mkdir -p "$WORK/tree2/models" "$WORK/tree2/build"
cp -r "$SRC/scripts" "$WORK/tree2/scripts"
cp "$SRC"/models/*.recipe "$SRC"/models/*.csv "$WORK/tree2/models/"
ln -s "$(cd "$(dirname "$BIN")" && pwd)" "$WORK/tree2/build/bin"
RUNS=20 HELDOUT_RUNS=4 bash "$WORK/tree2/scripts/make-bundle.sh" distilled >"$WORK/distilled.txt" 2>&1 || { cat "$WORK/distilled.txt"; false; }
check "the distilled recipe makes its teacher first" [ -f "$WORK/tree2/models/teacher-30000.bundle" ]
"$BIN" dataset summary "$WORK/tree2/data/distilled.h5" >"$WORK/distilled-data.txt"
check "the student's runs follow the teacher's" grep -q "made by: .*simulate .*--runs 20 --first-run 30000" "$WORK/distilled-data.txt"
"$BIN" bundle inspect "$WORK/tree2/models/distilled.bundle" >"$WORK/distilled-inspect.txt"
check "the student names its pool (twice) and its teacher" grep -q -- "--teacher models/distilled.pool,models/distilled.pool,models/teacher-30000.bundle" "$WORK/distilled-inspect.txt"
check "the distilled recipe scores the student" grep -q "^swarm rate: r " "$WORK/distilled.txt"
touch "$WORK/made"
RUNS=20 HELDOUT_RUNS=4 bash "$WORK/tree2/scripts/make-bundle.sh" distilled >"$WORK/distilled2.txt" 2>&1 || { cat "$WORK/distilled2.txt"; false; }
check "made again: the student not retrained" [ ! "$WORK/tree2/models/distilled.bundle" -nt "$WORK/made" ]
check "made again: the teacher not retrained" [ ! "$WORK/tree2/models/teacher-30000.bundle" -nt "$WORK/made" ]
# A recipe with a pooled teacher beside its teacher bundle: the pool is drawn from the teacher's
# dataset, counts POOL_WEIGHT times, and is not trained again when the recipe is made again.
{ grep -v '^POOL_' "$WORK/tree2/models/distilled.recipe"; echo "POOL_ROWS=500"; echo "POOL_WEIGHT=2"; echo "POOL_SEED=3"; } >"$WORK/tree2/models/pooled.recipe"
RUNS=20 HELDOUT_RUNS=4 bash "$WORK/tree2/scripts/make-bundle.sh" pooled >"$WORK/pooled.txt" 2>&1 || { cat "$WORK/pooled.txt"; false; }
check "a pooled recipe trains its pool from the teacher's runs" grep -q "one SVM of 337 interior robots, 500 rows of 20 runs" "$WORK/pooled.txt"
"$BIN" bundle inspect "$WORK/tree2/models/pooled.bundle" >"$WORK/pooled-inspect.txt"
check "the pooled student names its pool twice and its teacher" grep -q -- "--teacher models/pooled.pool,models/pooled.pool,models/teacher-30000.bundle" "$WORK/pooled-inspect.txt"
touch "$WORK/made-pooled"
RUNS=20 HELDOUT_RUNS=4 bash "$WORK/tree2/scripts/make-bundle.sh" pooled >"$WORK/pooled2.txt" 2>&1 || { cat "$WORK/pooled2.txt"; false; }
check "made again: the pool not retrained" [ ! "$WORK/tree2/models/pooled.pool" -nt "$WORK/made-pooled" ]
echo "POOL_SEED=4" >>"$WORK/tree2/models/pooled.recipe"
RUNS=20 HELDOUT_RUNS=4 bash "$WORK/tree2/scripts/make-bundle.sh" pooled >"$WORK/pooled3.txt" 2>&1 || { cat "$WORK/pooled3.txt"; false; }
check "another pool seed: the pool and the student made again" test "$WORK/tree2/models/pooled.pool" -nt "$WORK/made-pooled" -a "$WORK/tree2/models/pooled.bundle" -nt "$WORK/made-pooled"
{ grep -v '^TEACHER' "$WORK/tree2/models/pooled.recipe"; } >"$WORK/tree2/models/pool-alone.recipe"
expect_error "make-bundle: a pool needs a teacher" 2 "POOL_ROWS needs TEACHER" env RUNS=20 bash "$WORK/tree2/scripts/make-bundle.sh" pool-alone
{ cat "$WORK/tree2/models/pooled.recipe"; echo "POOL_WEIGHT=0"; } >"$WORK/tree2/models/pool-weightless.recipe"
expect_error "make-bundle: a pool weight of 0" 2 "POOL_WEIGHT must be 1 to 9" env RUNS=20 bash "$WORK/tree2/scripts/make-bundle.sh" pool-weightless
grep -v '^TEACHER=' "$WORK/tree2/models/distilled.recipe" >"$WORK/tree2/models/cycle-a.recipe"
cp "$WORK/tree2/models/cycle-a.recipe" "$WORK/tree2/models/cycle-b.recipe"
echo "TEACHER=cycle-b" >>"$WORK/tree2/models/cycle-a.recipe"
echo "TEACHER=cycle-a" >>"$WORK/tree2/models/cycle-b.recipe"
expect_error "make-bundle: teachers in a cycle" 2 "teacher cycle-a is one of the recipes it is made for: cycle-a cycle-b" env RUNS=20 bash "$WORK/tree2/scripts/make-bundle.sh" cycle-a
# The stacked recipe (issue 14, recommended.recipe): the MLP's runs and the MLP first, then the
# bundle's runs after them trained on its logit, scored; made again, nothing is trained again.
RUNS=20 HELDOUT_RUNS=4 bash "$WORK/tree2/scripts/make-bundle.sh" recommended >"$WORK/stacked-recipe.txt" 2>&1 || { cat "$WORK/stacked-recipe.txt"; false; }
"$BIN" dataset summary "$WORK/tree2/data/recommended-stack.h5" >"$WORK/stack-data.txt"
check "the stacked recipe's MLP runs come first" grep -q "made by: .*simulate .*--runs 20 --first-run 0 " "$WORK/stack-data.txt"
"$BIN" bundle inspect "$WORK/tree2/models/recommended.bundle" >"$WORK/stacked-recipe-inspect.txt"
check "the stacked recipe's bundle reads its MLP" grep -q -- "--features stacked --stack models/recommended.pool" "$WORK/stacked-recipe-inspect.txt"
check "the stacked recipe calibrates on half its runs" grep -q ": 10 runs, 10 held out for calibration" "$WORK/stacked-recipe-inspect.txt"
check "the stacked recipe scores its bundle" grep -q "^swarm rate: r " "$WORK/stacked-recipe.txt"
touch "$WORK/made-stacked"
RUNS=20 HELDOUT_RUNS=4 bash "$WORK/tree2/scripts/make-bundle.sh" recommended >"$WORK/stacked-recipe2.txt" 2>&1 || { cat "$WORK/stacked-recipe2.txt"; false; }
check "made again: the stacked bundle not trained again" [ ! "$WORK/tree2/models/recommended.bundle" -nt "$WORK/made-stacked" ]
check "made again: the MLP not trained again" [ ! "$WORK/tree2/models/recommended.pool" -nt "$WORK/made-stacked" ]
{ cat "$WORK/tree2/models/recommended.recipe"; echo "FIRST_RUN=5"; } >"$WORK/tree2/models/overlap.recipe"
expect_error "make-bundle: the bundle's runs overlap the MLP's" 2 "overlap the MLP's (0..19)" env RUNS=20 bash "$WORK/tree2/scripts/make-bundle.sh" overlap
{ grep -v '^FEATURES=' "$WORK/tree2/models/recommended.recipe"; echo "FEATURES=approach"; } >"$WORK/tree2/models/unstacked.recipe"
expect_error "make-bundle: STACK_RUNS needs the stacked set" 2 "STACK_RUNS needs FEATURES=stacked" env RUNS=20 bash "$WORK/tree2/scripts/make-bundle.sh" unstacked
"$BIN" layout --robots 20000 --json >"$WORK/big.json"
check "layout 20000" [ "$(json "$WORK/big.json" 'd["robots"]')" = "20000" ]

# ---- errors on the command line and on files
expect_error "unknown command" 2 "unknown command" "$BIN" frobnicate
expect_error "unknown flag" 2 "unknown flag --rnus" "$BIN" simulate --rnus 3
expect_error "flag without value" 2 "needs a value" "$BIN" simulate --runs
expect_error "bad integer" 2 "--runs: 'many'" "$BIN" simulate --runs many
expect_error "zero runs" 2 "--runs: '0'" "$BIN" simulate --runs 0
expect_error "bad scenario" 2 "scenario must be" "$BIN" simulate --scenario sideways --runs 1
expect_error "bad parity" 2 "parity must be" "$BIN" simulate --parity 2 --runs 1
expect_error "parity with generalized" 2 "only applies" "$BIN" simulate --scenario generalized --parity 1 --runs 1
expect_error "bad layout" 2 "unknown layout" "$BIN" layout --layout mars
expect_error "apo without wok dir" 2 "needs --wok-dir" "$BIN" layout --layout sdss-v-apo
expect_error "missing wok dir" 1 "cannot open" "$BIN" layout --layout sdss-v-apo --wok-dir "$WORK/nowhere"
expect_error "layout and robots" 2 "either --layout or --robots" "$BIN" layout --layout sdss-v-487 --robots 10
expect_error "trajectory needs one run" 2 "needs --runs 1" "$BIN" simulate --runs 2 --trajectory "$WORK/t.csv"
expect_error "resume needs out" 2 "need --out" "$BIN" simulate --runs 2 --resume
expect_error "negative buffer" 2 "--buffer-mm" "$BIN" simulate --runs 1 --buffer-mm -1
echo "not a dataset" >"$WORK/junk.h5"
expect_error "junk dataset" 1 "not an HDF5 file" "$BIN" dataset summary "$WORK/junk.h5"
expect_error "missing dataset" 1 "no such file" "$BIN" dataset summary "$WORK/missing.h5"

# ---- simulate: a small job, its JSON, determinism across thread counts
"$BIN" simulate --runs 6 --seed 11 --out "$WORK/small.h5" --json --quiet >"$WORK/small.json"
check "simulate exit 0" [ $? -eq 0 ]
check "simulate json keys" [ "$(json "$WORK/small.json" 'sorted(k for k in ["runs","robots","scenario","mean_convergence","collisions","seconds","outcome_checksum"] if k in d) == sorted(["runs","robots","scenario","mean_convergence","collisions","seconds","outcome_checksum"])')" = "True" ]
check "simulate json values" [ "$(json "$WORK/small.json" 'd["runs"], d["robots"], d["scenario"], d["collisions"], 0.6 < d["mean_convergence"] < 0.95')" = "6 487 constrained 0 True" ]
"$BIN" simulate --runs 6 --seed 11 --threads 1 --json --quiet >"$WORK/small1.json"
check "same outcome on 1 and 2 threads" [ "$(json "$WORK/small.json" 'd["outcome_checksum"]')" = "$(json "$WORK/small1.json" 'd["outcome_checksum"]')" ]
"$BIN" simulate --runs 6 --seed 12 --json --quiet >"$WORK/other.json"
check "other seed, other outcome" [ "$(json "$WORK/small.json" 'd["outcome_checksum"]')" != "$(json "$WORK/other.json" 'd["outcome_checksum"]')" ]
"$BIN" dataset summary "$WORK/small.h5" --json >"$WORK/summary.json"
check "summary matches simulate" [ "$(json "$WORK/summary.json" 'd["outcome_checksum"], d["completed_runs"], d["seed"]')" = "$(json "$WORK/small.json" 'd["outcome_checksum"], d["runs"], 11')" ]
expect_error "no silent overwrite" 1 "exists" "$BIN" simulate --runs 6 --seed 11 --out "$WORK/small.h5" --quiet
"$BIN" simulate --runs 4 --seed 11 --out "$WORK/small.h5" --overwrite --quiet >/dev/null
check "overwrite" [ "$(json <("$BIN" dataset summary "$WORK/small.h5" --json) 'd["runs"]')" = "4" ]
"$BIN" simulate --runs 6 --seed 11 --out "$WORK/small.h5" --overwrite --quiet >/dev/null
expect_error "resume another job" 1 "different job: its seed differs" "$BIN" simulate --runs 6 --seed 99 --out "$WORK/small.h5" --resume --quiet
"$BIN" simulate --runs 2 --scenario generalized --seed 3 --json --quiet >"$WORK/gen.json"
check "generalized" [ "$(json "$WORK/gen.json" 'd["scenario"], d["collisions"]')" = "generalized 0" ]
"$BIN" simulate --runs 3 --seed 2 --verify-collisions --json --quiet >"$WORK/verify.json"
check "every step verified" [ "$(json "$WORK/verify.json" 'd["collisions"]')" = "0" ]
"$BIN" simulate --runs 2 --seed 2 --quiet >"$WORK/text.txt"
check "text summary" grep -q "mean convergence" "$WORK/text.txt"
# Non-terminal progress: plain lines on stderr.
"$BIN" simulate --runs 2 --seed 2 >/dev/null 2>"$WORK/progress.txt"
check "plain progress lines" grep -q "^simulate: 2/2 (100.0%)" "$WORK/progress.txt"

# ---- interruption and resume: nothing done is lost, the result equals an uninterrupted job
"$BIN" simulate --robots 91 --runs 400 --seed 5 --threads 2 --json --quiet >"$WORK/ref.json"
REF=$(json "$WORK/ref.json" 'd["outcome_checksum"]')
"$BIN" simulate --robots 91 --runs 400 --seed 5 --threads 2 --out "$WORK/int.h5" --quiet >/dev/null 2>"$WORK/int.err" &
pid=$!
sleep 1.5
kill -INT $pid
code=0
wait $pid || code=$?
check "SIGINT exits 130" [ $code -eq 130 ]
check "SIGINT says how to resume" grep -q -- "--resume" "$WORK/int.err"
cp "$WORK/int.h5" "$WORK/part.h5"
partial=$(json <("$BIN" dataset summary "$WORK/int.h5" --json) 'd["completed_runs"]')
check "SIGINT kept finished runs" [ "$partial" -gt 0 ] && [ "$partial" -lt 400 ]
"$BIN" simulate --robots 91 --runs 400 --seed 5 --threads 2 --out "$WORK/int.h5" --resume --json --quiet >"$WORK/res.json"
check "resume after SIGINT equals uninterrupted" [ "$(json "$WORK/res.json" 'd["outcome_checksum"]')" = "$REF" ]
check "resume ran only the missing runs" [ "$(json "$WORK/res.json" 'd["runs_this_invocation"]')" -eq $((400 - partial)) ]
# SIGKILL: no chance to clean up; at most the runs in flight are lost.
"$BIN" simulate --robots 91 --runs 400 --seed 5 --threads 2 --out "$WORK/kill.h5" --quiet >/dev/null 2>&1 &
pid=$!
sleep 1.5
kill -KILL $pid
code=0
wait $pid 2>/dev/null || code=$?
check "SIGKILL ends the job (exit 137)" [ $code -eq 137 ]
killed=$(json <("$BIN" dataset summary "$WORK/kill.h5" --json) 'd["completed_runs"]')
check "SIGKILL kept finished runs" [ "$killed" -gt 0 ]
"$BIN" simulate --robots 91 --runs 400 --seed 5 --threads 2 --out "$WORK/kill.h5" --resume --json --quiet >"$WORK/kres.json"
check "resume after SIGKILL equals uninterrupted" [ "$(json "$WORK/kres.json" 'd["outcome_checksum"]')" = "$REF" ]
expect_error "incomplete dataset refused for export" 1 "incomplete dataset" "$BIN" dataset export --data "$WORK/part.h5" --csv "$WORK/part.csv"

# ---- corrupt and truncated datasets
cp "$WORK/small.h5" "$WORK/trunc.h5"
truncate -s 50000 "$WORK/trunc.h5"
expect_error "truncated dataset" 1 "truncated or corrupt" "$BIN" dataset summary "$WORK/trunc.h5"

# ---- trajectory and pictures
# The trajectory's run is the job's one run: exit 0 and its summary, not "interrupted" (issue 11).
for extra in "" "--scenario generalized" "--robots 19" "--out $WORK/traj.h5"; do
  code=0
  # shellcheck disable=SC2086
  "$BIN" simulate --runs 1 --seed 4 --trajectory "$WORK/traj.csv" --json --quiet $extra >"$WORK/traj.json" 2>"$WORK/traj.err" || code=$?
  check "simulate --trajectory $extra exits 0 (got $code)" [ "$code" -eq 0 ]
  check "simulate --trajectory $extra says nothing of an interruption" bash -c "! grep -q interrupted '$WORK/traj.err'"
  check "simulate --trajectory $extra summarises its one run" [ "$(json "$WORK/traj.json" 'd["runs"], d["runs_this_invocation"]')" = "1 1" ]
done
check "simulate --trajectory --out stores the run" [ "$(json <("$BIN" dataset summary "$WORK/traj.h5" --json) 'd["completed_runs"]')" = "1" ]
"$BIN" simulate --runs 1 --seed 4 --trajectory "$WORK/traj.csv" --quiet >/dev/null
check "trajectory header" [ "$(head -1 "$WORK/traj.csv")" = "step,robot_id,alpha_deg,beta_deg" ]
check "trajectory starts folded" [ "$(awk -F, '$1 == 0 && ($3 != "0.0" || $4 != "180.0")' "$WORK/traj.csv" | wc -l)" -eq 0 ]
check "trajectory has every robot at every step" [ $(( ($(wc -l <"$WORK/traj.csv") - 1) % 487 )) -eq 0 ]
"$BIN" render --data "$WORK/small.h5" --run 2 --out "$WORK/run.png" >/dev/null
check "render png" [ "$(head -c 8 "$WORK/run.png" | od -An -tx1 | tr -d ' ')" = "89504e470d0a1a0a" ]
"$BIN" render --seed 11 --run 2 --out "$WORK/run.svg" --size 800 >/dev/null
check "render svg from the seed" grep -q "robot-486" "$WORK/run.svg"
expect_error "render bad extension" 2 "png or .svg" "$BIN" render --data "$WORK/small.h5" --out "$WORK/run.gif"
expect_error "render missing run" 2 "run 99 is not in" "$BIN" render --data "$WORK/small.h5" --run 99 --out "$WORK/x.png"

# ---- CSV export and import: the same outcomes
"$BIN" dataset export --data "$WORK/small.h5" --csv "$WORK/small.csv" >/dev/null
check "export rows" [ "$(wc -l <"$WORK/small.csv")" -eq $((6 * 487 + 1)) ]
"$BIN" dataset import --csv "$WORK/small.csv" --out "$WORK/imported.h5" >/dev/null
check "import keeps the outcome checksum" [ "$(json <("$BIN" dataset summary "$WORK/imported.h5" --json) 'd["outcome_checksum"], d["source"]')" = "$(json "$WORK/small.json" 'd["outcome_checksum"]') import" ]
sed '5s/,0,1$/,0,7/; 5s/,0,0$/,0,7/' "$WORK/small.csv" >"$WORK/bad.csv"
expect_error "import bad flag" 2 "bad.csv:5: converged must be 0 or 1" "$BIN" dataset import --csv "$WORK/bad.csv" --out "$WORK/bad.h5"
head -100 "$WORK/small.csv" >"$WORK/short.csv"
expect_error "import missing robot" 2 "has no row for robot" "$BIN" dataset import --csv "$WORK/short.csv" --out "$WORK/short.h5"
awk -F, 'NR == 3 { $3 = 900 } { print }' OFS=, "$WORK/small.csv" >"$WORK/far.csv"
expect_error "import unreachable" 2 "far.csv:3: target" "$BIN" dataset import --csv "$WORK/far.csv" --out "$WORK/far.h5"

# ---- shards (deploy/slurm): runs K.. of a job, merged back into the single-process dataset
"$BIN" simulate --runs 3 --first-run 0 --seed 11 --out "$WORK/shard-a.h5" --quiet --json >"$WORK/shard-a.json"
"$BIN" simulate --runs 3 --first-run 3 --seed 11 --out "$WORK/shard-b.h5" --quiet >/dev/null
check "simulate --first-run reports it" [ "$(json "$WORK/shard-a.json" 'd["first_run"], d["runs"]')" = "0 3" ]
"$BIN" dataset merge --out "$WORK/merged.h5" --json "$WORK/shard-b.h5" "$WORK/shard-a.h5" >"$WORK/merge.json"
check "merged shards equal the single-process job" [ "$(json "$WORK/merge.json" 'd["outcome_checksum"], d["runs"]')" = "$(json "$WORK/small.json" 'd["outcome_checksum"], d["runs"]')" ]
expect_error "merge with a shard missing" 1 "runs 0..2 are missing" "$BIN" dataset merge --out "$WORK/m2.h5" "$WORK/shard-b.h5"
"$BIN" simulate --runs 3 --first-run 3 --seed 12 --out "$WORK/shard-c.h5" --quiet >/dev/null
expect_error "merge of different jobs" 1 "not a shard of the same job" "$BIN" dataset merge --out "$WORK/m3.h5" "$WORK/shard-a.h5" "$WORK/shard-c.h5"

# ---- learning: train, bundle, evaluate, tune on a small dataset
"$BIN" simulate --runs 60 --seed 21 --out "$WORK/learn.h5" --quiet >/dev/null
"$BIN" train --data "$WORK/learn.h5" --out "$WORK/learn.bundle" --json --quiet >"$WORK/train.json"
check "train json" [ "$(json "$WORK/train.json" 'd["robots"], d["support_vectors"] > 0, d["bundle"].endswith("learn.bundle"), "seconds" in d')" = "487 True True True" ]
"$BIN" bundle inspect "$WORK/learn.bundle" --json >"$WORK/inspect.json"
check "bundle inspect" [ "$(json "$WORK/inspect.json" 'd["robots"], d["scenario"], d["training_checksum"] == "'"$(json <("$BIN" dataset summary "$WORK/learn.h5" --json) 'd["outcome_checksum"]')"'"')" = "487 constrained True" ]
# Issue 14: the served model scored on held-out runs of another seed, and the learning curve.
"$BIN" simulate --runs 20 --seed 22 --out "$WORK/heldout.h5" --quiet >/dev/null
"$BIN" bundle score "$WORK/learn.bundle" --data "$WORK/heldout.h5" --group 5 --json >"$WORK/score.json"
check "bundle score json" [ "$(json "$WORK/score.json" 'd["runs"], d["selection_groups"], -1 <= d["rate_r"] <= 1, abs(d["rate_r2"] - d["rate_r"] ** 2) < 1e-12, 0 <= d["ba_population_weighted"] <= 1, d["rate_mae_constant_pp"] > 0, d["oracle_gain_pp"] >= d["selection_gain_pp"], d["support_vectors"] > 0')" = "20 4 True True True True True True" ]
"$BIN" bundle score "$WORK/learn.bundle" --data "$WORK/heldout.h5" >"$WORK/score.txt"
check "bundle score text" grep -q "^swarm rate: r -\?[0-9.]* (r2 [0-9.]*), MAE [0-9.]* pp (a constant: [0-9.]* pp)" "$WORK/score.txt"
"$BIN" simulate --scenario generalized --runs 3 --seed 23 --out "$WORK/heldout-gen.h5" --quiet >/dev/null
expect_error "bundle score: another scenario" 2 "the held-out runs are generalized; the bundle is constrained" "$BIN" bundle score "$WORK/learn.bundle" --data "$WORK/heldout-gen.h5"
expect_error "bundle score needs --data" 2 "give BUNDLE and --data HELDOUT" "$BIN" bundle score "$WORK/learn.bundle"
"$BIN" train --data "$WORK/learn.h5" --first-runs 30 --out "$WORK/first30.bundle" --json --quiet >"$WORK/first30.json"
check "train --first-runs: 27 training and 3 calibration runs" [ "$(json "$WORK/first30.json" 'd["training_runs"], d["calibration_runs"]')" = "27 3" ]
expect_error "train --first-runs beyond the dataset" 2 "first-runs" "$BIN" train --data "$WORK/learn.h5" --first-runs 61 --out "$WORK/x.bundle" --quiet
ASTROCONV_BIN="$(dirname "$BIN")" bash "$SRC/scripts/learning-curve.sh" "$WORK/learn.h5" "$WORK/heldout.h5" "$WORK/curve" 20,60 >"$WORK/curve.log"
check "learning curve: a point per N" [ "$(json "$WORK/curve/curve.json" '[p["first_runs"] for p in d["points"]], [p["runs"] for p in d["points"]], [p["training_runs"] for p in d["points"]]')" = "[20, 60] [20, 20] [18, 54]" ]
check "learning curve: its table and plot" bash -c "[ \$(grep -c '^| [0-9]' '$WORK/curve/curve.md') -eq 2 ] && [ \$(stat -c %s '$WORK/curve/curve.png') -gt 10000 ]"
check "learning curve: the 60-run point is the full bundle's score" [ "$(json "$WORK/curve/curve-60.json" 'd["rate_r"], d["ba_population_weighted"]')" = "$(json "$WORK/score.json" 'd["rate_r"], d["ba_population_weighted"]')" ]
expect_error "learning curve: a bad point" 2 "is not a run count" bash "$SRC/scripts/learning-curve.sh" "$WORK/learn.h5" "$WORK/heldout.h5" "$WORK/curve" 20,abc
# Distillation (issue 14): a student trained on the held-out seed's runs from learn.bundle's
# decision values; its support vectors are its own runs, it is served and scored like any bundle.
"$BIN" simulate --runs 30 --seed 24 --out "$WORK/student.h5" --quiet >/dev/null
"$BIN" train --data "$WORK/student.h5" --teacher "$WORK/learn.bundle" --teacher-epsilon 0.05 --teacher-c 2 --out "$WORK/student.bundle" --json --quiet >"$WORK/student.json"
check "train --teacher json" [ "$(json "$WORK/student.json" 'd["teacher_checksums"][0], d["training_runs"], d["stored_runs"] <= 27, d["support_vectors"] > 0')" = "$(json "$WORK/train.json" 'd["bundle_checksum"]') 27 True True" ]
"$BIN" bundle score "$WORK/student.bundle" --data "$WORK/heldout.h5" --group 5 --json >"$WORK/student-score.json"
"$BIN" train --data "$WORK/student.h5" --teacher "$WORK/learn.bundle,$WORK/first30.bundle" --out "$WORK/student2.bundle" --json --quiet >"$WORK/student2.json"
check "two teachers" [ "$(json "$WORK/student2.json" 'len(d["teacher_checksums"])')" = "2" ]
"$BIN" bundle inspect "$WORK/student.bundle" --json >"$WORK/student-inspect.json"
check "the bundle records its teacher, C and tube" [ "$(json "$WORK/student-inspect.json" 'd["teachers"], float(d["teacher_c"]), float(d["teacher_epsilon"]), d["format_version"]')" = "$(json "$WORK/train.json" '[d["bundle_checksum"]]') 2.0 0.05 5" ]
check "an ordinary bundle records no teacher" [ "$(json "$WORK/inspect.json" 'd["teachers"], float(d["teacher_c"])')" = "[] 0.0" ]
# Two teachers give their mean: the same teacher twice is that teacher (halving and adding is exact).
"$BIN" train --data "$WORK/student.h5" --teacher "$WORK/learn.bundle,$WORK/learn.bundle" --teacher-epsilon 0.05 --teacher-c 2 --out "$WORK/student-twice.bundle" --quiet >/dev/null
"$BIN" bundle export-libsvm "$WORK/student-twice.bundle" --robot 100 --out "$WORK/twice100.model" >/dev/null
"$BIN" bundle export-libsvm "$WORK/student.bundle" --robot 100 --out "$WORK/once100.model" >/dev/null
check "a teacher given twice is that teacher" cmp -s "$WORK/twice100.model" "$WORK/once100.model"
expect_error "--teacher-c needs --teacher" 2 "need --teacher" "$BIN" train --data "$WORK/student.h5" --teacher-c 2 --out "$WORK/x.bundle" --quiet
expect_error "an empty teacher entry" 2 "an empty entry in" "$BIN" train --data "$WORK/student.h5" --teacher "$WORK/learn.bundle," --out "$WORK/x.bundle" --quiet
expect_error "a missing teacher" 1 "no such file" "$BIN" train --data "$WORK/student.h5" --teacher "$WORK/learn.bundle,$WORK/nonesuch.bundle" --out "$WORK/x.bundle" --quiet
check "the student is served and scored" [ "$(json "$WORK/student-score.json" 'd["runs"], -1 <= d["rate_r"] <= 1')" = "20 True" ]
# Ridge distillation: every training run a centre, the coefficients fitted to the teacher on runs
# whose outcomes are not read (a job's targets alone: --max-steps 1).
"$BIN" simulate --runs 40 --seed 25 --max-steps 1 --out "$WORK/labelled.h5" --quiet >/dev/null
"$BIN" train --data "$WORK/student.h5" --teacher "$WORK/learn.bundle" --teacher-fit ridge --fit-data "$WORK/labelled.h5" --fit-runs 35 --out "$WORK/ridge.bundle" --json --quiet >"$WORK/ridge.json"
check "a ridge student keeps every training run in every model" [ "$(json "$WORK/ridge.json" 'd["stored_runs"], d["support_vectors"], d["teacher_checksums"][0]')" = "27 $((27 * 487)) $(json "$WORK/train.json" 'd["bundle_checksum"]')" ]
"$BIN" bundle inspect "$WORK/ridge.bundle" --json >"$WORK/ridge-inspect.json"
check "the bundle records the ridge fit" [ "$(json "$WORK/ridge-inspect.json" 'd["teacher_fit"], d["teacher_fit_runs"], d["teacher_fit_checksum"], d["teacher_lambda"]')" = "ridge 35 $(json <("$BIN" dataset summary "$WORK/labelled.h5" --json) 'd["outcome_checksum"]') 1e-05" ]
check "an SVR student records its fit" [ "$(json "$WORK/student-inspect.json" 'd["teacher_fit"], d["teacher_fit_runs"]')" = "svr 0" ]
check "bundle inspect names the ridge fit" bash -c "'$BIN' bundle inspect '$WORK/ridge.bundle' | grep -q 'ridge fits on 35 teacher-labelled runs'"
"$BIN" bundle score "$WORK/ridge.bundle" --data "$WORK/heldout.h5" --json >"$WORK/ridge-score.json"
check "the ridge student is served and scored" [ "$(json "$WORK/ridge-score.json" 'd["runs"], -1 <= d["rate_r"] <= 1')" = "20 True" ]
"$BIN" train --data "$WORK/student.h5" --teacher "$WORK/learn.bundle" --teacher-fit ridge --out "$WORK/ridge-self.bundle" --json --quiet >"$WORK/ridge-self.json"
check "without --fit-data the training runs are labelled" [ "$(json <("$BIN" bundle inspect "$WORK/ridge-self.bundle" --json) 'd["teacher_fit_runs"], d["teacher_fit_checksum"]')" = "30 $(json <("$BIN" dataset summary "$WORK/student.h5" --json) 'd["outcome_checksum"]')" ]
"$BIN" train --data "$WORK/student.h5" --teacher "$WORK/learn.bundle" --teacher-fit ridge --fit-data "$WORK/labelled.h5" --centres 10 --out "$WORK/ridge10.bundle" --json --quiet >"$WORK/ridge10.json"
check "--centres: the first N training runs, stored alone" [ "$(json "$WORK/ridge10.json" 'd["stored_runs"], d["support_vectors"], d["training_runs"]')" = "10 4870 10" ]
expect_error "--centres beyond the training runs" 2 "centres" "$BIN" train --data "$WORK/student.h5" --teacher "$WORK/learn.bundle" --teacher-fit ridge --centres 28 --out "$WORK/x.bundle" --quiet
expect_error "--fit-data needs --teacher-fit ridge" 2 "need --teacher-fit ridge" "$BIN" train --data "$WORK/student.h5" --teacher "$WORK/learn.bundle" --fit-data "$WORK/labelled.h5" --out "$WORK/x.bundle" --quiet
expect_error "--teacher-fit needs --teacher" 2 "need --teacher" "$BIN" train --data "$WORK/student.h5" --teacher-fit ridge --out "$WORK/x.bundle" --quiet
expect_error "an unknown --teacher-fit" 2 "'lasso' is not svr or ridge" "$BIN" train --data "$WORK/student.h5" --teacher "$WORK/learn.bundle" --teacher-fit lasso --out "$WORK/x.bundle" --quiet
expect_error "the SVR's C with a ridge" 2 "not with --teacher-fit ridge" "$BIN" train --data "$WORK/student.h5" --teacher "$WORK/learn.bundle" --teacher-fit ridge --teacher-c 2 --out "$WORK/x.bundle" --quiet
expect_error "--fit-runs beyond the fit data" 2 "fit-runs" "$BIN" train --data "$WORK/student.h5" --teacher "$WORK/learn.bundle" --teacher-fit ridge --fit-data "$WORK/labelled.h5" --fit-runs 41 --out "$WORK/x.bundle" --quiet
# Jobs of a few short runs on two workers, where the first worker can take every run and end
# before the second starts: the job used to count a worker it never started and wait for it for
# ever (a CI run hung here; 3 of 30 such jobs hung before the fix). Each must end, well within
# the limit (SIGKILL 5 s after it).
for k in $(seq 1 20); do
  rm -f "$WORK/tiny.h5"
  check "a job of 3 short runs on 2 threads ends ($k)" timeout -k 5 60 "$BIN" simulate --robots 19 --runs 3 --seed "$k" --max-steps 1 --threads 2 --out "$WORK/tiny.h5" --quiet
done
"$BIN" simulate --robots 19 --runs 3 --seed 25 --max-steps 1 --out "$WORK/labelled19.h5" --quiet >/dev/null
expect_error "--fit-data of another layout" 2 "--fit-data" "$BIN" train --data "$WORK/student.h5" --teacher "$WORK/learn.bundle" --teacher-fit ridge --fit-data "$WORK/labelled19.h5" --out "$WORK/x.bundle" --quiet
"$BIN" train --data "$WORK/student.h5" --teacher "$WORK/learn.bundle" --teacher-epsilon 5 --out "$WORK/flat.bundle" --json --quiet >"$WORK/flat.json"
check "a tube wider than every teacher value: no support vector" [ "$(json "$WORK/flat.json" 'd["support_vectors"]')" = "0" ]
expect_error "--teacher-epsilon needs --teacher" 2 "need --teacher" "$BIN" train --data "$WORK/student.h5" --teacher-epsilon 0.1 --out "$WORK/x.bundle" --quiet
"$BIN" simulate --scenario generalized --runs 10 --seed 25 --out "$WORK/student-gen.h5" --quiet >/dev/null
expect_error "a teacher of another scenario" 2 "the training runs are generalized; the bundle is constrained" "$BIN" train --data "$WORK/student-gen.h5" --teacher "$WORK/learn.bundle" --out "$WORK/x.bundle" --quiet
expect_error "a teacher that is no bundle" 1 "--teacher: " "$BIN" train --data "$WORK/student.h5" --teacher "$WORK/student.h5" --out "$WORK/x.bundle" --quiet
expect_error "a bad tube" 2 "teacher-epsilon" "$BIN" train --data "$WORK/student.h5" --teacher "$WORK/learn.bundle" --teacher-epsilon -1 --out "$WORK/x.bundle" --quiet
# A pooled teacher (issue 14): one SVM of the interior robots' rows, a bundle teaching the rest.
"$BIN" pool train --data "$WORK/learn.h5" --features approach --clearance-clip 2 --rows 2000 --out "$WORK/learn.pool" --json --quiet >"$WORK/pool.json"
check "pool train json" [ "$(json "$WORK/pool.json" 'd["pooled_robots"], d["training_runs"], d["rows"], d["dimension"], d["support_vectors"] > 0')" = "337 60 2000 20 True" ]
"$BIN" pool decisions "$WORK/learn.pool" --data "$WORK/heldout.h5" --out "$WORK/pool-dec.csv" --quiet
check "pool decisions: the interior robots of every run" [ "$(tail -n +2 "$WORK/pool-dec.csv" | wc -l)" = "$((20 * 337))" ]
"$BIN" train --data "$WORK/student.h5" --teacher "$WORK/learn.pool,$WORK/learn.bundle" --out "$WORK/pooled-student.bundle" --json --quiet >"$WORK/pooled-student.json"
check "a pooled teacher beside a bundle" [ "$(json "$WORK/pooled-student.json" 'd["teacher_checksums"][0], len(d["teacher_checksums"]), d["support_vectors"] > 0')" = "$(json "$WORK/pool.json" 'd["checksum"]') 2 True" ]
"$BIN" bundle score "$WORK/pooled-student.bundle" --data "$WORK/heldout.h5" --json >"$WORK/pooled-student-score.json"
check "the pooled teacher's student is served" [ "$(json "$WORK/pooled-student-score.json" 'd["runs"]')" = "20" ]
expect_error "a pooled teacher alone leaves robots untaught" 2 "is covered by no teacher" "$BIN" train --data "$WORK/student.h5" --teacher "$WORK/learn.pool" --out "$WORK/x.bundle" --quiet
expect_error "pool train needs the approach features" 2 "--features approach" "$BIN" pool train --data "$WORK/learn.h5" --out "$WORK/x.pool"
expect_error "pool train: the paper features" 2 "needs the approach features" "$BIN" pool train --data "$WORK/learn.h5" --features paper --out "$WORK/x.pool" --quiet
expect_error "pool decisions: another scenario" 2 "the runs are generalized; the pooled teacher is constrained" "$BIN" pool decisions "$WORK/learn.pool" --data "$WORK/heldout-gen.h5" --out "$WORK/x.csv" --quiet
head -c 2000 "$WORK/learn.pool" >"$WORK/cut.pool"
expect_error "a pooled teacher cut short" 1 "truncated" "$BIN" train --data "$WORK/student.h5" --teacher "$WORK/cut.pool,$WORK/learn.bundle" --out "$WORK/x.bundle" --quiet
# The pooled MLP: every row of the fitted runs, the last runs pick the epoch; a teacher as the SVM is.
"$BIN" pool train --model mlp --data "$WORK/learn.h5" --features approach --clearance-clip 2 --layers 16,8 --epochs 3 --batch 64 --validation-runs 6 --out "$WORK/learn-mlp.pool" --json --quiet >"$WORK/pool-mlp.json"
check "pool train --model mlp json" [ "$(json "$WORK/pool-mlp.json" 'd["model"], d["training_runs"], d["rows"], d["validation_runs"], d["parameters"], 1 <= d["best_epoch"] <= 3, 0 < d["validation_auc"] <= 1')" = "mlp 60 $((54 * 337)) 6 $(((20 + 1) * 16 + (16 + 1) * 8 + 8 + 1)) True True" ]
check "an MLP pool is format version 2" [ "$(head -n 1 "$WORK/learn-mlp.pool")" = "astroconv-pooled-teacher 2" ]
"$BIN" pool decisions "$WORK/learn-mlp.pool" --data "$WORK/heldout.h5" --out "$WORK/pool-mlp-dec.csv" --quiet
check "MLP pool decisions: the interior robots of every run" [ "$(tail -n +2 "$WORK/pool-mlp-dec.csv" | wc -l)" = "$((20 * 337))" ]
"$BIN" train --data "$WORK/student.h5" --teacher "$WORK/learn-mlp.pool,$WORK/learn.bundle" --out "$WORK/mlp-student.bundle" --json --quiet >"$WORK/mlp-student.json"
check "an MLP pool teaches beside a bundle" [ "$(json "$WORK/mlp-student.json" 'd["teacher_checksums"][0], d["support_vectors"] > 0')" = "$(json "$WORK/pool-mlp.json" 'd["checksum"]') True" ]
# A pool of every robot (their missing neighbours marked) teaches alone.
"$BIN" pool train --model mlp --robots all --data "$WORK/learn.h5" --features approach --clearance-clip 2 --layers 8 --epochs 2 --out "$WORK/learn-all.pool" --json --quiet >"$WORK/pool-all.json"
check "pool train --robots all json" [ "$(json "$WORK/pool-all.json" 'd["robots"], d["pooled_robots"], d["dimension"], d["validation_runs"], d["rows"]')" = "all 487 32 2 $((58 * 487))" ]
"$BIN" train --data "$WORK/student.h5" --teacher "$WORK/learn-all.pool" --out "$WORK/all-student.bundle" --json --quiet >"$WORK/all-student.json"
check "a pool of all robots teaches alone" [ "$(json "$WORK/all-student.json" 'd["teacher_checksums"], d["robots"]')" = "['$(json "$WORK/pool-all.json" 'd["checksum"]')'] 487" ]
# Stacking (issue 14): per-robot SVMs on the all-robot MLP's logit, served with the MLP inside.
"$BIN" train --data "$WORK/student.h5" --features stacked --stack "$WORK/learn-all.pool" --out "$WORK/stacked.bundle" --json --quiet >"$WORK/stacked.json"
check "train --features stacked json" [ "$(json "$WORK/stacked.json" 'd["features"], d["robots"], d["support_vectors"] > 0')" = "stacked 487 True" ]
"$BIN" bundle inspect "$WORK/stacked.bundle" --json >"$WORK/stacked-inspect.json"
check "a stacked bundle records its MLP and the pool's clip" [ "$(json "$WORK/stacked-inspect.json" 'd["format_version"], d["stack_pool_checksum"], d["stack_layers"], d["clearance_clip_mm"]')" = "6 $(json "$WORK/pool-all.json" 'd["checksum"]') [32, 8, 1] 2" ]
check "bundle inspect names the stacked MLP" grep -q "^features: stacked (the logit of a pooled MLP of every robot, layers 32-8-1" <("$BIN" bundle inspect "$WORK/stacked.bundle")
"$BIN" bundle score "$WORK/stacked.bundle" --data "$WORK/heldout.h5" --group 5 --json >"$WORK/stacked-score.json"
check "a stacked bundle is scored on held-out runs" [ "$(json "$WORK/stacked-score.json" 'd["runs"], -1 <= d["rate_r"] <= 1, 0 <= d["ba_population_weighted"] <= 1')" = "20 True True" ]
# Shards of a stacked bundle merge into the bundle one train makes; shards of two MLPs do not.
"$BIN" train --data "$WORK/student.h5" --features stacked --stack "$WORK/learn-all.pool" --shard 0/2 --out "$WORK/st0.models" --quiet >/dev/null
"$BIN" train --data "$WORK/student.h5" --features stacked --stack "$WORK/learn-all.pool" --shard 1/2 --out "$WORK/st1.models" --quiet >/dev/null
"$BIN" bundle merge --data "$WORK/student.h5" --out "$WORK/st-merged.bundle" "$WORK/st1.models" "$WORK/st0.models" >/dev/null
"$BIN" bundle score "$WORK/st-merged.bundle" --data "$WORK/heldout.h5" --group 5 --json >"$WORK/st-merged-score.json"
check "merged stacked shards score as the whole bundle" [ "$(json "$WORK/st-merged-score.json" 'd["rate_r"], d["support_vectors"], d["auc"]')" = "$(json "$WORK/stacked-score.json" 'd["rate_r"], d["support_vectors"], d["auc"]')" ]
"$BIN" pool train --model mlp --robots all --data "$WORK/learn.h5" --features approach --clearance-clip 2 --layers 4 --epochs 1 --out "$WORK/learn-all4.pool" --quiet >/dev/null
"$BIN" train --data "$WORK/student.h5" --features stacked --stack "$WORK/learn-all4.pool" --shard 1/2 --out "$WORK/st1b.models" --quiet >/dev/null
expect_error "shards of two stacked MLPs do not merge" 1 "its stacked MLP differs" "$BIN" bundle merge --data "$WORK/student.h5" --out "$WORK/x.bundle" "$WORK/st0.models" "$WORK/st1b.models"
expect_error "stacked: --stack is needed" 2 "go together" "$BIN" train --data "$WORK/student.h5" --features stacked --out "$WORK/x.bundle" --quiet
expect_error "stacked: --stack without the set" 2 "go together" "$BIN" train --data "$WORK/student.h5" --stack "$WORK/learn-all.pool" --out "$WORK/x.bundle" --quiet
expect_error "stacked: an interior pool" 2 "takes an MLP of all robots" "$BIN" train --data "$WORK/student.h5" --features stacked --stack "$WORK/learn-mlp.pool" --out "$WORK/x.bundle" --quiet
expect_error "stacked: an SVM pool" 2 "takes an MLP of all robots" "$BIN" train --data "$WORK/student.h5" --features stacked --stack "$WORK/learn.pool" --out "$WORK/x.bundle" --quiet
expect_error "stacked: the rows take the pool's clip" 2 "take the --stack MLP's clip" "$BIN" train --data "$WORK/student.h5" --features stacked --stack "$WORK/learn-all.pool" --clearance-clip 1 --out "$WORK/x.bundle" --quiet
expect_error "stacked: another scenario" 2 "the runs are generalized; the pooled teacher is constrained" "$BIN" train --data "$WORK/heldout-gen.h5" --features stacked --stack "$WORK/learn-all.pool" --out "$WORK/x.bundle" --quiet
expect_error "stacked: not on the MLP's own runs" 2 "was trained on these runs" "$BIN" train --data "$WORK/learn.h5" --features stacked --stack "$WORK/learn-all.pool" --out "$WORK/x.bundle" --quiet
expect_error "pool train: not the stacked set" 2 "pooled rows need --features approach or ring" "$BIN" pool train --data "$WORK/learn.h5" --features stacked --out "$WORK/x.pool" --quiet
expect_error "stacked: a bundle is not a pool" 2 "not a pooled teacher" "$BIN" train --data "$WORK/student.h5" --features stacked --stack "$WORK/learn.bundle" --out "$WORK/x.bundle" --quiet
"$BIN" pool export --data "$WORK/heldout.h5" --robots all --features approach --clearance-clip 2 --out "$WORK/rows-all.npy" --quiet
check "pool export --robots all: every robot, 32 features" [ "$(stat -c %s "$WORK/rows-all.npy")" = "$((128 + 20 * 487 * 35 * 4))" ]
expect_error "pool train: an unknown robot set" 2 "unknown pooled robots 'edge'" "$BIN" pool train --robots edge --data "$WORK/learn.h5" --features approach --out "$WORK/x.pool" --quiet
expect_error "pool train: SVM flags for the MLP" 2 "--sigma is for --model svm" "$BIN" pool train --model mlp --sigma 2 --data "$WORK/learn.h5" --features approach --out "$WORK/x.pool" --quiet
expect_error "pool train: MLP flags for the SVM" 2 "--epochs is for --model mlp" "$BIN" pool train --epochs 2 --data "$WORK/learn.h5" --features approach --out "$WORK/x.pool" --quiet
expect_error "pool train: an unknown model" 2 "unknown pooled model 'tree'" "$BIN" pool train --model tree --data "$WORK/learn.h5" --features approach --out "$WORK/x.pool" --quiet
expect_error "pool train: bad layers" 2 "--layers: '16,,8'" "$BIN" pool train --model mlp --layers 16,,8 --data "$WORK/learn.h5" --features approach --out "$WORK/x.pool" --quiet
expect_error "pool train: validation takes every run" 2 "leave none of the 60 runs" "$BIN" pool train --model mlp --validation-runs 60 --data "$WORK/learn.h5" --features approach --out "$WORK/x.pool" --quiet
# The pooled rows for teachers fitted elsewhere: a NumPy file, run, robot, converged, the row.
"$BIN" pool export --data "$WORK/heldout.h5" --features approach --clearance-clip 2 --out "$WORK/rows.npy" --quiet
check "pool export: the .npy header" [ "$(python3 -c "
import ast, sys
b = open(sys.argv[1], 'rb').read(128)
n = b[8] + 256 * b[9]
h = ast.literal_eval(b[10:10 + n].decode())
print(b[:8] == b'\\x93NUMPY\\x01\\x00', 10 + n, h['descr'], h['fortran_order'], h['shape'])
" "$WORK/rows.npy")" = "True 128 <f4 False ($((20 * 337)), 23)" ]
check "pool export: its size" [ "$(stat -c %s "$WORK/rows.npy")" = "$((128 + 20 * 337 * 23 * 4))" ]
check "pool export: the labels are the runs' outcomes" [ "$(python3 -c "
import struct, sys
b = open(sys.argv[1], 'rb').read()[128:]
v = struct.unpack('<%df' % (len(b) // 4), b)
rows = [v[i:i + 23] for i in range(0, len(v), 23)]
print(len(rows), sum(r[2] for r in rows) == sum(int(l.split(',')[3]) for l in open(sys.argv[2]).read().split()[1:]), rows[337][0], rows[1][1] > rows[0][1])
" "$WORK/rows.npy" "$WORK/pool-dec.csv")" = "$((20 * 337)) True 1.0 True" ]
expect_error "pool export needs the approach features" 2 "--features approach" "$BIN" pool export --data "$WORK/heldout.h5" --out "$WORK/x.npy"
expect_error "pool: an unknown action" 2 "unknown action 'fit'" "$BIN" pool fit
"$BIN" bundle export-libsvm "$WORK/learn.bundle" --robot 10 --out "$WORK/r10.model" >/dev/null
check "export-libsvm header" grep -q "^kernel_type rbf" "$WORK/r10.model"
if command -v svm-predict >/dev/null; then
  # libsvm's own tool classifies the model's own support vectors; it must read the file.
  awk '/^SV$/ {sv=1; next} sv { $1 = ($1 > 0 ? "1" : "-1"); print }' "$WORK/r10.model" >"$WORK/r10.sv"
  check "svm-predict reads the exported model" bash -c "svm-predict '$WORK/r10.sv' '$WORK/r10.model' '$WORK/r10.out' >/dev/null && [ \$(wc -l <'$WORK/r10.out') -gt 0 ]"
fi
expect_error "export-libsvm bad robot" 2 "--robot" "$BIN" bundle export-libsvm "$WORK/learn.bundle" --robot 999 --out "$WORK/x.model"
head -c 1000 "$WORK/learn.bundle" >"$WORK/cut.bundle"
expect_error "truncated bundle" 1 "checksum mismatch" "$BIN" bundle inspect "$WORK/cut.bundle"
expect_error "--wok-dir only for apo datasets" 2 "only used with sdss-v-apo datasets" "$BIN" train --data "$WORK/learn.h5" --out "$WORK/x.bundle" --wok-dir "$WOK" --quiet
check "a lattice bundle has no names" [ "$(json "$WORK/inspect.json" 'd["named_robots"], d["fiducials"], d["format_version"]')" = "0 0 5" ]
expect_error "train needs data" 2 "--data and --out are required" "$BIN" train --out "$WORK/x.bundle"
printf 'neighbourhood_type,omega1,sigma\n6,abc,1\n' >"$WORK/bad-hyper.csv"
expect_error "bad hyper file" 2 "bad-hyper.csv:2" "$BIN" train --data "$WORK/learn.h5" --out "$WORK/x.bundle" --hyper "$WORK/bad-hyper.csv" --quiet
"$BIN" evaluate --data "$WORK/learn.h5" --folds 3 --sample-per-type 1 --report "$WORK/report" --json --quiet >"$WORK/eval.json"
check "evaluate json" [ "$(json "$WORK/eval.json" 'd["scenario"], d["folds"], d["robots_evaluated"], sorted(d["svm"]) == sorted(d["knn"]) == ["auc","ba","f1","precision","tnr","tpr"], 0 <= d["svm"]["ba"] <= 1, d["rate_mae_pp"] >= 0')" = "constrained 3 4 True True True" ]
check "evaluate report" grep -q "Swarm averages" "$WORK/report/report.md"
check "evaluate json: the swarm rate's agreement figures" [ "$(json "$WORK/eval.json" 'all(k in d for k in ["rate_r", "rate_r2", "rate_mae_constant_pp", "selection_gain_pp", "oracle_gain_pp", "rate_sd_simulated_pp", "rate_sd_predicted_pp", "selection_groups"]), d["rate_mae_constant_pp"] >= 0, d["selection_groups"]')" = "True True 0" ]
check "evaluate report: the agreement table" grep -q "MAE of the prediction / of a constant" "$WORK/report/report.md"
expect_error "evaluate bad robot" 2 "--robots: '600'" "$BIN" evaluate --data "$WORK/learn.h5" --robots 1,600 --report "$WORK/r2"
"$BIN" tune --data "$WORK/learn.h5" --folds 3 --sample-per-type 1 --omega 0.5,1 --sigma 1 --knn-k 5,11 --out "$WORK/tuned.csv" --json --quiet >"$WORK/tune.json"
check "tune writes a hyper file train accepts" bash -c "head -1 '$WORK/tuned.csv' | grep -q '^neighbourhood_type,omega1,sigma,knn_k$' && '$BIN' train --data '$WORK/learn.h5' --out '$WORK/tuned.bundle' --hyper '$WORK/tuned.csv' --quiet >/dev/null"
# Sharded training (deploy/slurm): the merged bundle holds the single-process models.
for k in 0 1; do "$BIN" train --data "$WORK/learn.h5" --shard $k/2 --out "$WORK/part$k.models" --quiet >/dev/null; done
"$BIN" bundle merge --data "$WORK/learn.h5" --out "$WORK/merged.bundle" --json "$WORK/part1.models" "$WORK/part0.models" >"$WORK/bmerge.json"
check "bundle merge json" [ "$(json "$WORK/bmerge.json" 'd["robots"], d["shards"], d["support_vectors"]')" = "487 2 $(json "$WORK/train.json" 'd["support_vectors"]')" ]
"$BIN" bundle export-libsvm "$WORK/merged.bundle" --robot 243 --out "$WORK/m243.model" >/dev/null
"$BIN" bundle export-libsvm "$WORK/learn.bundle" --robot 243 --out "$WORK/s243.model" >/dev/null
check "merged shards' model equals the single-process one" cmp -s "$WORK/m243.model" "$WORK/s243.model"
# A distilled bundle trained in shards (a cluster's student) is the single-process student.
for k in 0 1; do "$BIN" train --data "$WORK/student.h5" --teacher "$WORK/learn.bundle" --teacher-epsilon 0.05 --teacher-c 2 --shard $k/2 --out "$WORK/spart$k.models" --quiet >/dev/null; done
"$BIN" bundle merge --data "$WORK/student.h5" --out "$WORK/smerged.bundle" "$WORK/spart0.models" "$WORK/spart1.models" >/dev/null
"$BIN" bundle export-libsvm "$WORK/smerged.bundle" --robot 300 --out "$WORK/sm300.model" >/dev/null
"$BIN" bundle export-libsvm "$WORK/student.bundle" --robot 300 --out "$WORK/ss300.model" >/dev/null
check "a student's shards merge into the single-process student" cmp -s "$WORK/sm300.model" "$WORK/ss300.model"
"$BIN" train --data "$WORK/student.h5" --teacher "$WORK/learn.bundle" --teacher-epsilon 0.05 --teacher-c 3 --shard 1/2 --out "$WORK/spart1c3.models" --quiet >/dev/null
expect_error "shards distilled with another C do not merge" 1 "its distillation (teachers, fit, C, tube or ridge) differs" "$BIN" bundle merge --data "$WORK/student.h5" --out "$WORK/x.bundle" "$WORK/spart0.models" "$WORK/spart1c3.models"
expect_error "bundle merge with a shard missing" 1 "is in none of the shards" "$BIN" bundle merge --data "$WORK/learn.h5" --out "$WORK/x.bundle" "$WORK/part0.models"
expect_error "bad --shard" 2 "--shard: '2/2'" "$BIN" train --data "$WORK/learn.h5" --shard 2/2 --out "$WORK/x.models" --quiet
expect_error "a shard of another dataset" 1 "was not trained on" "$BIN" bundle merge --data "$WORK/small.h5" --out "$WORK/x.bundle" "$WORK/part0.models" "$WORK/part1.models"

# The clearance feature set: recorded in the bundle, reported by evaluate; a bad name is refused.
"$BIN" train --data "$WORK/learn.h5" --out "$WORK/clear.bundle" --features clearance --json --quiet >"$WORK/clear.json"
check "train --features clearance" [ "$(json "$WORK/clear.json" 'd["features"]')" = "clearance" ]
check "bundle records the feature set" [ "$(json <("$BIN" bundle inspect "$WORK/clear.bundle" --json) 'd["features"], float(d["clearance_clip_mm"])')" = "clearance 1.0" ]
"$BIN" evaluate --data "$WORK/learn.h5" --folds 3 --robots 0,5 --features clearance --report "$WORK/report-c" --json --quiet >"$WORK/eval-c.json"
check "evaluate --features clearance" [ "$(json "$WORK/eval-c.json" 'd["features"], d["robots_evaluated"]')" = "clearance 2" ]
check "evaluate report names the feature set" grep -q "SVM features: \*\*clearance\*\*" "$WORK/report-c/report.md"
# Issue 11 §2: whatever the dataset, train writes a bundle the server serves (bundle inspect makes
# the server's checks), or fails. Few runs, so that some pair's clearance never reaches the clip.
for runs in 10 13; do
  for scenario in constrained generalized; do
    check "simulate $runs $scenario runs" quiet "$BIN" simulate --runs "$runs" --seed 5 --scenario "$scenario" --out "$WORK/tiny-$runs-$scenario.h5" --quiet
    for features in paper clearance clearance-30; do
      set -- --features "${features%-30}"
      [ "$features" = clearance-30 ] && set -- "$@" --clearance-clip 30
      check "train on $runs $scenario runs ($features) writes a servable bundle" quiet "$BIN" train --data "$WORK/tiny-$runs-$scenario.h5" "$@" --out "$WORK/tiny.bundle" --quiet
      check "bundle inspect accepts it ($runs $scenario, $features)" quiet "$BIN" bundle inspect "$WORK/tiny.bundle"
    done
  done
done
# Shards trained with different calibration splits cannot share terms: merge refuses, and leaves
# no file behind.
check "a shard with calibration seed 1" quiet "$BIN" train --data "$WORK/learn.h5" --shard 0/2 --seed 1 --out "$WORK/split1.models" --quiet
check "a shard with calibration seed 2" quiet "$BIN" train --data "$WORK/learn.h5" --shard 1/2 --seed 2 --out "$WORK/split2.models" --quiet
expect_error "bundle merge refuses an unservable bundle" 1 "cannot be served: bundle: model 243 scales robot" "$BIN" bundle merge --data "$WORK/learn.h5" --out "$WORK/split.bundle" "$WORK/split1.models" "$WORK/split2.models"
check "the unservable bundle was removed" [ ! -e "$WORK/split.bundle" ]
expect_error "unknown feature set" 2 "unknown feature set 'poses'" "$BIN" train --data "$WORK/learn.h5" --out "$WORK/x.bundle" --features poses --quiet

# ---- fields of targets for the planner loop (issue 13 §1)
"$BIN" field --seed 4 --out "$WORK/field.csv" --json >"$WORK/field.json"
check "field json" [ "$(json "$WORK/field.json" 'd["targets"], d["robots"], d["reachable_pairs"] > 2 * d["targets"], 2.6 < d["mean_robots_per_target"] < 3.3, d["priorities"], sum(d["targets_per_priority"])')" = "974 487 True True 3 974" ]
check "field csv" [ "$(head -1 "$WORK/field.csv")" = "target_id,x_mm,y_mm,priority" ] && [ "$(wc -l <"$WORK/field.csv")" -eq 975 ]
check "field: the same seed, the same field" quiet "$BIN" field --seed 4 --out "$WORK/field-again.csv"
check "field: same seed equal files" cmp -s "$WORK/field.csv" "$WORK/field-again.csv"
check "field: another seed, another field" quiet "$BIN" field --seed 5 --out "$WORK/field-other.csv"
check "field: other seed differs" bash -c "! cmp -s '$WORK/field.csv' '$WORK/field-other.csv'"
"$BIN" field --robots 91 --targets-per-robot 3 --priorities 5 --out "$WORK/field91.csv" --json >"$WORK/field91.json"
check "field options" [ "$(json "$WORK/field91.json" 'd["targets"], d["robots"], d["priorities"]')" = "273 91 5" ]
"$BIN" field import --csv "$WORK/field.csv" --json >"$WORK/import.json"
check "field import of a written field: nothing skipped, same counts" [ "$(json "$WORK/import.json" 'd["targets"], d["skipped"], d["reachable_pairs"]')" = "974 0 $(json "$WORK/field.json" 'd["reachable_pairs"]')" ]
{ cat "$WORK/field.csv"; echo "5000,0.0,-900.0,1"; echo "5001,900.0,0.0,2"; } >"$WORK/field-plus.csv"
"$BIN" field import --csv "$WORK/field-plus.csv" --out "$WORK/field-kept.csv" --json >"$WORK/import2.json"
check "field import skips and counts unreachable targets" [ "$(json "$WORK/import2.json" 'd["targets"], d["skipped"]')" = "974 2" ]
check "field import --out keeps the reachable ones" cmp -s "$WORK/field.csv" "$WORK/field-kept.csv"
printf 'target_id,x_mm,y_mm,priority\n1,15,0,1\n2,abc,0,1\n' >"$WORK/field-bad.csv"
expect_error "field import names a malformed line" 2 "field-bad.csv:3: column 'x_mm': 'abc' is not a finite number" "$BIN" field import --csv "$WORK/field-bad.csv"
printf 'target_id,x_mm,y_mm,priority\n1,15,0,1\n1,16,0,1\n' >"$WORK/field-dup.csv"
expect_error "field import refuses a duplicate id" 2 "field-dup.csv:3: target_id 1 is given twice" "$BIN" field import --csv "$WORK/field-dup.csv"
expect_error "field import of a missing file" 1 "cannot open" "$BIN" field import --csv "$WORK/none.csv"
expect_error "field needs --out" 2 "--out is required" "$BIN" field
expect_error "field: bad priorities" 2 "--priorities: '0'" "$BIN" field --priorities 0 --out "$WORK/x.csv"
expect_error "field: unknown flag" 2 "unknown flag" "$BIN" field --quiet-not-a-flag --out "$WORK/x.csv"

# ---- the baseline planner (issue 13 §2): an exact integer program, every rule kept
"$BIN" assign --field "$WORK/field.csv" --out "$WORK/base.csv" --seed 2 --json >"$WORK/assign.json"
check "assign json" [ "$(json "$WORK/assign.json" 'd["robots"], d["science"] + d["sky"], d["science"] > 450, sum(d["per_priority"]) == d["science"], d["weights"], d["optimal"], d["gap"], d["value"] == sum(w * c for w, c in zip(d["weights"], d["per_priority"]))')" = "487 487 True True [3, 2, 1] True 0 True" ]
check "assign file: header and rows" [ "$(head -1 "$WORK/base.csv")" = "robot_id,x_mm,y_mm,parity,target_id" ] && [ "$(wc -l <"$WORK/base.csv")" -eq 488 ]
check "assign file: sky robots have no target_id" [ "$(awk -F, 'NR > 1 && $5 == ""' "$WORK/base.csv" | wc -l)" -eq "$(json "$WORK/assign.json" 'd["sky"]')" ]
check "assign file: each target at most once" [ "$(awk -F, 'NR > 1 && $5 != "" { print $5 }' "$WORK/base.csv" | sort | uniq -d | wc -l)" -eq 0 ]
check "assign: the same seed, the same file" bash -c "'$BIN' assign --field '$WORK/field.csv' --out '$WORK/base2.csv' --seed 2 >/dev/null && cmp -s '$WORK/base.csv' '$WORK/base2.csv'"
"$BIN" assign --field "$WORK/field.csv" --out "$WORK/base-gen.csv" --scenario generalized --json >"$WORK/assign-gen.json"
check "assign generalized: parities free, at least the constrained value" [ "$(json "$WORK/assign-gen.json" 'd["value"] >= '"$(json "$WORK/assign.json" 'd["value"]')"', d["scenario"]')" = "True generalized" ]
"$BIN" simulate --assignment "$WORK/base.csv" --json --quiet >"$WORK/base-sim.json"
check "the baseline's assignment simulates without collisions" [ "$(json "$WORK/base-sim.json" 'd["runs"], d["collisions"], d["source"]')" = "1 0 assignment" ]
expect_error "assign needs --field" 2 "--field is required" "$BIN" assign --out "$WORK/x.csv"
expect_error "assign: malformed field" 2 "field-bad.csv:3" "$BIN" assign --field "$WORK/field-bad.csv" --out "$WORK/x.csv"
expect_error "assign: bad time limit" 2 "--time-limit-s" "$BIN" assign --field "$WORK/field.csv" --out "$WORK/x.csv" --time-limit-s 0

# ---- the optimizer (issue 13 §4), offline, on the small bundle trained above
"$BIN" optimize --bundle "$WORK/learn.bundle" --field "$WORK/field.csv" --initial "$WORK/base.csv" --max-moves 400 --budget-ms 0 --seed 3 --out "$WORK/opt.csv" --json >"$WORK/opt.json"
check "optimize json: keep-counts raises the objective, keeps the counts" [ "$(json "$WORK/opt.json" 'd["moves_tried"], d["moves_accepted"] > 0, d["objective_after"] > d["objective_before"], d["per_priority_after"] == d["per_priority_before"], d["mode"]')" = "400 True True True keep-counts" ]
check "optimize: the same seed, the same assignment" bash -c "'$BIN' optimize --bundle '$WORK/learn.bundle' --field '$WORK/field.csv' --initial '$WORK/base.csv' --max-moves 400 --budget-ms 0 --seed 3 --out '$WORK/opt2.csv' >/dev/null && cmp -s '$WORK/opt.csv' '$WORK/opt2.csv'"
"$BIN" simulate --assignment "$WORK/opt.csv" --json --quiet >"$WORK/opt-sim.json"
check "the optimized assignment simulates without collisions" [ "$(json "$WORK/opt-sim.json" 'd["collisions"]')" = "0" ]
"$BIN" optimize --bundle "$WORK/learn.bundle" --field "$WORK/field.csv" --initial "$WORK/base.csv" --mode trade --max-moves 400 --budget-ms 0 --out "$WORK/trade.csv" --json >"$WORK/trade.json"
check "optimize trade mode" [ "$(json "$WORK/trade.json" 'd["mode"], d["objective_after"] > d["objective_before"]')" = "trade True" ]
printf 'robot_id,converged\n5,0\n6,1\n40,0\n' >"$WORK/dead.csv"
"$BIN" optimize --bundle "$WORK/learn.bundle" --field "$WORK/field.csv" --initial "$WORK/base.csv" --repair "$WORK/dead.csv" --changes 2 --out "$WORK/rep.csv" --json >"$WORK/rep.json"
check "optimize --repair changes deadlocked robots only" [ "$(json "$WORK/rep.json" 'd["mode"], len(d["changes"]), sorted(c["robot"] for c in d["changes"])')" = "repair 2 [5, 40]" ]
check "repair leaves the other robots" [ "$(diff <(awk -F, 'NR > 1 && $1 != 5 && $1 != 40' "$WORK/base.csv") <(awk -F, 'NR > 1 && $1 != 5 && $1 != 40' "$WORK/rep.csv") | wc -l)" -eq 0 ]
awk -F, 'BEGIN { OFS = "," } NR == 2 { $5 = 999999 } { print }' "$WORK/base.csv" >"$WORK/base-badid.csv"
expect_error "optimize: an initial target the field lacks" 2 "robot 0: target_id 999999 is not in the field" "$BIN" optimize --bundle "$WORK/learn.bundle" --field "$WORK/field.csv" --initial "$WORK/base-badid.csv" --out "$WORK/x.csv"
expect_error "optimize: no budget" 2 "give --budget-ms or --max-moves" "$BIN" optimize --bundle "$WORK/learn.bundle" --field "$WORK/field.csv" --budget-ms 0 --out "$WORK/x.csv"
expect_error "optimize: bad mode" 2 "unknown optimizer mode 'best'" "$BIN" optimize --bundle "$WORK/learn.bundle" --field "$WORK/field.csv" --mode best --out "$WORK/x.csv"

# ---- planner-bench (issue 13 §5) on the small bundle: a few fields, the report and the JSON
"$BIN" planner-bench --bundle "$WORK/learn.bundle" --fields 3 --variants 4 --max-moves 300 --repair-rounds 2 --seed 5 --report "$WORK/pbench" --json --quiet >"$WORK/pbench.json"
check "planner-bench json" [ "$(json "$WORK/pbench.json" 'd["fields"], sorted(k for k in ("baseline","ranked","optimized","oracle") if "converged_science" in d[k]), len(d["gain_ci95"]), d["gain_ci95"][0] <= d["gain_pp"] <= d["gain_ci95"][1], d["oracle"]["converged_weight"] >= d["baseline"]["converged_weight"], d["priority1_lost_fields"], "spearman_within_field" in d, d["optimize_ms_p50"] > 0, "random" in d["repair"]')" = "3 ['baseline', 'optimized', 'oracle', 'ranked'] 2 True True 0 True True True" ]
check "planner-bench report and figures" bash -c "grep -q '^| optimized |' '$WORK/pbench/report.md' && [ \$(wc -l <'$WORK/pbench/fields.dat') -eq 4 ] && [ -s '$WORK/pbench/gain.png' ] && [ -s '$WORK/pbench/predicted.png' ]"
expect_error "planner-bench needs a bundle" 2 "--bundle is required" "$BIN" planner-bench --fields 2
expect_error "planner-bench: buffer differs from the bundle's" 2 "differs from the bundle's" "$BIN" planner-bench --bundle "$WORK/learn.bundle" --fields 1 --buffer-mm 1.5

# ---- simulating given assignments (issue 13 §3): a dataset's own runs reproduce its outcomes
check "export the 6-run job" quiet "$BIN" dataset export --data "$WORK/small.h5" --csv "$WORK/given.csv"
"$BIN" simulate --assignment "$WORK/given.csv" --out "$WORK/given.h5" --json --quiet >"$WORK/given.json"
check "simulate --assignment of a dataset's runs gives its outcomes" [ "$(json "$WORK/given.json" 'd["outcome_checksum"], d["runs"], d["source"], d["candidates"]')" = "$(json "$WORK/small.json" 'd["outcome_checksum"]') 6 assignment [0, 1, 2, 3, 4, 5]" ]
check "its dataset holds the same outcomes" [ "$(json <("$BIN" dataset summary "$WORK/given.h5" --json) 'd["outcome_checksum"]')" = "$(json "$WORK/small.json" 'd["outcome_checksum"]')" ]
"$BIN" simulate --assignment "$WORK/given.csv" --out "$WORK/given.h5" --resume --json --quiet >"$WORK/given2.json"
check "simulate --assignment --resume of a finished job runs nothing" [ "$(json "$WORK/given2.json" 'd["runs_this_invocation"], d["outcome_checksum"]')" = "0 $(json "$WORK/small.json" 'd["outcome_checksum"]')" ]
"$BIN" simulate --runs 2 --scenario generalized --seed 3 --out "$WORK/gen2.h5" --json --quiet >"$WORK/gen2.json"
check "export a generalized job" quiet "$BIN" dataset export --data "$WORK/gen2.h5" --csv "$WORK/gen2.csv"
"$BIN" simulate --assignment "$WORK/gen2.csv" --json --quiet >"$WORK/gen2-again.json"
check "a generalized file is simulated as generalized, same outcomes" [ "$(json "$WORK/gen2-again.json" 'd["scenario"], d["outcome_checksum"]')" = "generalized $(json "$WORK/gen2.json" 'd["outcome_checksum"]')" ]
expect_error "--resume with another assignment file" 1 "the existing file is a different job" "$BIN" simulate --assignment "$WORK/gen2.csv" --out "$WORK/given.h5" --resume --quiet
cp "$WORK/given.csv" "$WORK/given-orig.csv"
awk -F, 'BEGIN { OFS = "," } NR == 3 { $3 = $3 + 0.0001 } { print }' "$WORK/given-orig.csv" >"$WORK/given.csv"
expect_error "--resume after the file's assignments changed" 1 "different job: its sampler parameters differs" "$BIN" simulate --assignment "$WORK/given.csv" --out "$WORK/given.h5" --resume --quiet
cp "$WORK/given-orig.csv" "$WORK/given.csv"
awk -F, 'BEGIN { OFS = "," } NR == 3 { $3 = 900 } { print }' "$WORK/given.csv" >"$WORK/given-far.csv"
expect_error "simulate --assignment names an unreachable target's robot" 2 "given-far.csv: assignment 0: robot 1: target (900," "$BIN" simulate --assignment "$WORK/given-far.csv"
awk -F, 'NR != 5' "$WORK/given.csv" >"$WORK/given-missing.csv"
expect_error "simulate --assignment names a missing robot" 2 "assignment 0 has no row for robot 3" "$BIN" simulate --assignment "$WORK/given-missing.csv"
expect_error "simulate --assignment with --runs" 2 "--runs does not go with --assignment" "$BIN" simulate --assignment "$WORK/given.csv" --runs 3
expect_error "a constrained simulation of mixed parities" 2 "the file's parities differ" "$BIN" simulate --assignment "$WORK/gen2.csv" --scenario constrained
# Two robots whose beta arms cross at their targets: robot 0 at alpha 0, beta 90, robot 1 (base
# 22.4, 0) at alpha 180, beta 20 (their fibres at (7.4, 15) and (0.9046, -5.1303)).
printf 'robot_id,x_mm,y_mm\n0,7.4,15\n1,0.904616,-5.130302\n' >"$WORK/crossing.csv"
expect_error "simulate --assignment refuses target poses that collide" 2 "robots 0 and 1 collide at their targets" "$BIN" simulate --robots 2 --assignment "$WORK/crossing.csv"

# ---- the file is standard HDF5: h5py reads it and recomputes the outcome checksum
if "$PY" -c "import h5py, numpy" 2>/dev/null; then
  check "h5py reads the dataset" "$PY" "$SRC/tests/read_dataset_h5py.py" "$WORK/small.h5" "$(json "$WORK/small.json" 'd["outcome_checksum"]')"
else
  echo "SKIP h5py (python3-h5py not installed)"
fi

summary
