#!/usr/bin/env bash
# Builds models/NAME.bundle from models/NAME.recipe when it is missing: simulates the recipe's
# dataset (data/NAME.h5, resumable) and trains the bundle, then prints its summary. Needs a
# build (scripts/build.sh). A recipe of the real wok (LAYOUT=sdss-v-apo) needs the SDSS-V tables
# (wokCoords.csv, positionerTable.csv, fiducialCoords.csv, from SDSS's public kaiju repository,
# python/kaiju/etc/): WOK_DIR=path/to/kaiju/python/kaiju/etc. RUNS=N overrides the recipe's
# run count (a quick trial of a recipe; the bundle is then not the recipe's). With HELDOUT_RUNS the
# bundle is scored on held-out runs of HELDOUT_SEED and the figures printed (HELDOUT_RUNS=N in
# the environment overrides the recipe's count). A recipe with TEACHER=OTHER is a distilled
# bundle (docs/LEARNING.md, "Distillation"): models/OTHER.bundle is made first from its own
# recipe, then this recipe's runs (from FIRST_RUN of the job, so that they are not the teacher's)
# are trained on the teacher's decision values (TEACHER_C, TEACHER_EPSILON: the SVR's C and tube).
# With POOL_ROWS=N beside TEACHER, a pooled teacher (astroconv pool train, docs/LEARNING.md "Pooled
# teachers") of N rows of the teacher's dataset is trained into models/NAME.pool first and teaches
# the interior robots with the teacher bundle (POOL_WEIGHT: how many times it counts in their mean,
# default 1; POOL_SIGMA, POOL_OMEGA1, POOL_SEED: its SVM's width, class weight and the rows' seed).
# A recipe with STACK_RUNS=N is stacked (FEATURES=stacked; docs/LEARNING.md "Stacking"): the N runs
# from STACK_FIRST_RUN (default 0) of the same job are simulated into data/NAME-stack.h5, an MLP of
# every robot's pooled rows (astroconv pool train --model mlp --robots all, the approach features
# clipped to CLIP; STACK_LAYERS, STACK_EPOCHS, STACK_VALIDATION_RUNS: its --layers, --epochs and
# --validation-runs) is trained on them into models/NAME.pool, and the bundle's runs (from
# FIRST_RUN, after the MLP's) are trained on its logit (train --features stacked --stack); a RUNS
# override shrinks both datasets to RUNS runs (refused when they then overlap: RUNS at most
# FIRST_RUN - STACK_FIRST_RUN). CALIBRATION_FRACTION: train's --calibration-fraction.
# HYPER is optional (train's --hyper).
# Usage: scripts/make-bundle.sh NAME   (e.g. default, sdss-v-apo)
set -euo pipefail
# WOK_DIR as the caller meant it, before the cd to the tree's root.
if [ -n "${WOK_DIR:-}" ]; then
  WOK_DIR=$(cd "$WOK_DIR" 2>/dev/null && pwd) || { echo "make-bundle: WOK_DIR: no such folder" >&2; exit 2; }
fi
cd "$(dirname "$0")/.."
NAME="${1:?usage: scripts/make-bundle.sh NAME (models/NAME.recipe)}"
RECIPE="models/$NAME.recipe"
[ -f "$RECIPE" ] || { echo "make-bundle: no recipe $RECIPE" >&2; exit 2; }
RUNS_OVERRIDE="${RUNS:-}"
HELDOUT_OVERRIDE="${HELDOUT_RUNS:-}"
FEATURES="" CLIP="" HELDOUT_RUNS="" HELDOUT_SEED="" FIRST_RUN=0 TEACHER="" TEACHER_C="" TEACHER_EPSILON=""
POOL_ROWS="" POOL_WEIGHT=1 POOL_SIGMA="" POOL_OMEGA1="" POOL_SEED="" HYPER=""
STACK_RUNS="" STACK_FIRST_RUN=0 STACK_LAYERS="" STACK_EPOCHS="" STACK_VALIDATION_RUNS="" CALIBRATION_FRACTION=""
# shellcheck disable=SC1090
source <(grep -E '^[A-Z_]+=' "$RECIPE")
RUNS="${RUNS_OVERRIDE:-$RUNS}"
if [ -n "$STACK_RUNS" ] && [ -n "$RUNS_OVERRIDE" ]; then
  # A trial: the MLP's runs shrink too, and its validation runs take pool train's default.
  STACK_RUNS="$RUNS_OVERRIDE" STACK_VALIDATION_RUNS=""
fi
HELDOUT_RUNS="${HELDOUT_OVERRIDE:-$HELDOUT_RUNS}"
BIN=build/bin/astroconv
LAYOUT_FLAGS=(--layout "$LAYOUT")
NAME_FLAGS=()
if [ "$LAYOUT" = "sdss-v-apo" ]; then
  [ -n "${WOK_DIR:-}" ] || { echo "make-bundle: $RECIPE is the real wok: set WOK_DIR to the folder of SDSS's wokCoords.csv, positionerTable.csv and fiducialCoords.csv (kaiju's python/kaiju/etc/)" >&2; exit 2; }
  LAYOUT_FLAGS+=(--wok-dir "$WOK_DIR")
  # The bundle records the tables' positioner and hole ids and fiducials.
  NAME_FLAGS=(--wok-dir "$WOK_DIR")
fi
# Optional recipe keys: FEATURES (paper, clearance, approach) and CLIP (--clearance-clip).
FEATURE_FLAGS=()
if [ -n "$FEATURES" ]; then FEATURE_FLAGS+=(--features "$FEATURES"); fi
if [ -n "$CLIP" ] && [ -z "$STACK_RUNS" ]; then FEATURE_FLAGS+=(--clearance-clip "$CLIP"); fi
TRAIN_FLAGS=()
if [ -n "$HYPER" ]; then TRAIN_FLAGS+=(--hyper "$HYPER"); fi
if [ -n "$CALIBRATION_FRACTION" ]; then TRAIN_FLAGS+=(--calibration-fraction "$CALIBRATION_FRACTION"); fi
# A stacked recipe: the MLP's runs and the MLP (made again only when their keys change).
STACK_SUM=""
if [ -n "$STACK_RUNS" ]; then
  [ "$FEATURES" = stacked ] || { echo "make-bundle: $RECIPE: STACK_RUNS needs FEATURES=stacked" >&2; exit 2; }
  [ -n "$CLIP" ] || { echo "make-bundle: $RECIPE: STACK_RUNS needs CLIP (the MLP's rows' clip)" >&2; exit 2; }
  [ -z "$TEACHER" ] || { echo "make-bundle: $RECIPE: a stacked recipe has no TEACHER" >&2; exit 2; }
  if [ "$FIRST_RUN" -lt $((STACK_FIRST_RUN + STACK_RUNS)) ] && [ $((FIRST_RUN + RUNS)) -gt "$STACK_FIRST_RUN" ]; then
    echo "make-bundle: $RECIPE: the bundle's runs ($FIRST_RUN..$((FIRST_RUN + RUNS - 1))) overlap the MLP's ($STACK_FIRST_RUN..$((STACK_FIRST_RUN + STACK_RUNS - 1))): its logits there are fitted, not predicted" >&2
    exit 2
  fi
  STACK_DATA_SUM=$(printf '%s\n' "$LAYOUT" "$SCENARIO" "$STACK_RUNS" "$SEED" "first run $STACK_FIRST_RUN" | sha256sum | cut -c1-16)
  STACK_FLAGS=(--model mlp --robots all --features approach --clearance-clip "$CLIP")
  if [ -n "$STACK_LAYERS" ]; then STACK_FLAGS+=(--layers "$STACK_LAYERS"); fi
  if [ -n "$STACK_EPOCHS" ]; then STACK_FLAGS+=(--epochs "$STACK_EPOCHS"); fi
  if [ -n "$STACK_VALIDATION_RUNS" ]; then STACK_FLAGS+=(--validation-runs "$STACK_VALIDATION_RUNS"); fi
  STACK_SUM=$(printf '%s\n' "$STACK_DATA_SUM" "${STACK_FLAGS[@]}" | sha256sum | cut -c1-16)
  # The MLP's runs are simulated only when the MLP is to be trained (again).
  if [ ! -f "models/$NAME.pool" ] || [ "$(cat "models/$NAME.pool.recipe" 2>/dev/null)" != "$STACK_SUM" ]; then
    mkdir -p data
    if [ -f "data/$NAME-stack.h5" ] && [ "$(cat "data/$NAME-stack.h5.recipe" 2>/dev/null)" != "$STACK_DATA_SUM" ]; then
      echo "make-bundle: data/$NAME-stack.h5 is not $RECIPE's: kept as data/$NAME-stack.h5.old, simulating again" >&2
      mv -f "data/$NAME-stack.h5" "data/$NAME-stack.h5.old"
    fi
    echo "$STACK_DATA_SUM" >"data/$NAME-stack.h5.recipe"  # before: an interrupted simulation resumes
    "$BIN" simulate "${LAYOUT_FLAGS[@]}" --scenario "$SCENARIO" --runs "$STACK_RUNS" --first-run "$STACK_FIRST_RUN" --seed "$SEED" --out "data/$NAME-stack.h5" --resume
    rm -f "models/$NAME.pool"
    "$BIN" pool train --data "data/$NAME-stack.h5" "${STACK_FLAGS[@]}" --out "models/$NAME.pool"
    echo "$STACK_SUM" >"models/$NAME.pool.recipe"
  fi
  FEATURE_FLAGS+=(--stack "models/$NAME.pool")
fi
# Optional keys of a distilled bundle: the teacher (made first, with the same RUNS override) and
# the SVR's parameters.
TEACHER_FLAGS=()
TEACHER_SUM=""
if [ -n "$TEACHER" ]; then
  # The recipes being made, outermost first: a teacher already among them is a cycle.
  CHAIN="${MAKE_BUNDLE_CHAIN:-} $NAME"
  case " $CHAIN " in *" $TEACHER "*)
    echo "make-bundle: $RECIPE's teacher $TEACHER is one of the recipes it is made for:$CHAIN" >&2; exit 2 ;;
  esac
  # The teacher is made without scoring (NO_HELDOUT): its held-out runs are not the point.
  RUNS="$RUNS_OVERRIDE" NO_HELDOUT=1 MAKE_BUNDLE_CHAIN="$CHAIN" bash scripts/make-bundle.sh "$TEACHER" >/dev/null
  TEACHER_SUM=$(cat "models/$TEACHER.bundle.recipe")
  TEACHER_FLAGS=(--teacher "models/$TEACHER.bundle")
  if [ -n "$TEACHER_C" ]; then TEACHER_FLAGS+=(--teacher-c "$TEACHER_C"); fi
  if [ -n "$TEACHER_EPSILON" ]; then TEACHER_FLAGS+=(--teacher-epsilon "$TEACHER_EPSILON"); fi
fi
POOL_SUM=""
if [ -n "$POOL_ROWS" ]; then
  [ -n "$TEACHER" ] || { echo "make-bundle: $RECIPE: POOL_ROWS needs TEACHER (the pool is drawn from the teacher's runs; the teacher teaches the robots it does not cover)" >&2; exit 2; }
  case "$POOL_WEIGHT" in [1-9]) ;; *) echo "make-bundle: $RECIPE: POOL_WEIGHT must be 1 to 9" >&2; exit 2 ;; esac
  POOL_FLAGS=(--rows "$POOL_ROWS" "${FEATURE_FLAGS[@]}")
  if [ -n "$POOL_SIGMA" ]; then POOL_FLAGS+=(--sigma "$POOL_SIGMA"); fi
  if [ -n "$POOL_OMEGA1" ]; then POOL_FLAGS+=(--omega1 "$POOL_OMEGA1"); fi
  if [ -n "$POOL_SEED" ]; then POOL_FLAGS+=(--seed "$POOL_SEED"); fi
  POOL_SUM=$(printf '%s\n' "$TEACHER_SUM" "${POOL_FLAGS[@]}" | sha256sum | cut -c1-16)
  if [ ! -f "models/$NAME.pool" ] || [ "$(cat "models/$NAME.pool.recipe" 2>/dev/null)" != "$POOL_SUM" ]; then
    rm -f "models/$NAME.pool"
    "$BIN" pool train --data "data/$TEACHER.h5" "${POOL_FLAGS[@]}" --out "models/$NAME.pool"
    echo "$POOL_SUM" >"models/$NAME.pool.recipe"
  fi
  POOLS=""
  for _ in $(seq "$POOL_WEIGHT"); do POOLS+="models/$NAME.pool,"; done
  TEACHER_FLAGS[1]="$POOLS${TEACHER_FLAGS[1]}"
fi
mkdir -p data
# What the dataset and the bundle were made from: a file made from another recipe (an older
# default, a RUNS trial) is made again, not reused; an old dataset is kept beside as .old.
DATA_KEYS=("$LAYOUT" "$SCENARIO" "$RUNS" "$SEED")
if [ "$FIRST_RUN" != 0 ]; then DATA_KEYS+=("first run $FIRST_RUN"); fi
DATA_SUM=$(printf '%s\n' "${DATA_KEYS[@]}" | sha256sum | cut -c1-16)
BUNDLE_KEYS=("$DATA_SUM" "$HYPER" "$FEATURES" "$CLIP")
if [ -n "$CALIBRATION_FRACTION" ]; then BUNDLE_KEYS+=("calibration $CALIBRATION_FRACTION"); fi
if [ -n "$STACK_SUM" ]; then BUNDLE_KEYS+=("stack $STACK_SUM"); fi
if [ -n "$TEACHER" ]; then BUNDLE_KEYS+=("teacher $TEACHER_SUM" "$TEACHER_C" "$TEACHER_EPSILON"); fi
if [ -n "$POOL_SUM" ]; then BUNDLE_KEYS+=("pool $POOL_SUM" "$POOL_WEIGHT"); fi
BUNDLE_SUM=$(printf '%s\n' "${BUNDLE_KEYS[@]}" | cat - ${HYPER:+"$HYPER"} | sha256sum | cut -c1-16)
if [ -f "data/$NAME.h5" ] && [ "$(cat "data/$NAME.h5.recipe" 2>/dev/null)" != "$DATA_SUM" ]; then
  echo "make-bundle: data/$NAME.h5 is not $RECIPE's dataset: kept as data/$NAME.h5.old, simulating again" >&2
  mv -f "data/$NAME.h5" "data/$NAME.h5.old"
fi
if [ -f "models/$NAME.bundle" ] && [ "$(cat "models/$NAME.bundle.recipe" 2>/dev/null)" != "$BUNDLE_SUM" ]; then
  echo "make-bundle: models/$NAME.bundle was not made from $RECIPE as it is now: training again" >&2
  rm -f "models/$NAME.bundle"
fi
if [ ! -f "models/$NAME.bundle" ]; then
  echo "$DATA_SUM" >"data/$NAME.h5.recipe"  # before: an interrupted simulation resumes
  "$BIN" simulate "${LAYOUT_FLAGS[@]}" --scenario "$SCENARIO" --runs "$RUNS" --first-run "$FIRST_RUN" --seed "$SEED" --out "data/$NAME.h5" --resume
  "$BIN" train --data "data/$NAME.h5" "${TRAIN_FLAGS[@]}" "${FEATURE_FLAGS[@]}" "${NAME_FLAGS[@]}" "${TEACHER_FLAGS[@]}" --out "models/$NAME.bundle"
  echo "$BUNDLE_SUM" >"models/$NAME.bundle.recipe"
fi
"$BIN" bundle inspect "models/$NAME.bundle"
# HELDOUT_RUNS and HELDOUT_SEED: runs of another seed the bundle is scored on as the server
# predicts (astroconv bundle score): the swarm rate's r is what a planner steers by (issue 14).
if [ -n "$HELDOUT_RUNS" ] && [ -z "${NO_HELDOUT:-}" ]; then
  HELD_SUM=$(printf '%s\n' "$LAYOUT" "$SCENARIO" "$HELDOUT_RUNS" "$HELDOUT_SEED" | sha256sum | cut -c1-16)
  if [ "$(cat "data/$NAME-heldout.h5.recipe" 2>/dev/null)" != "$HELD_SUM" ]; then rm -f "data/$NAME-heldout.h5"; fi
  echo "$HELD_SUM" >"data/$NAME-heldout.h5.recipe"
  "$BIN" simulate "${LAYOUT_FLAGS[@]}" --scenario "$SCENARIO" --runs "$HELDOUT_RUNS" --seed "$HELDOUT_SEED" --out "data/$NAME-heldout.h5" --resume --quiet >/dev/null
  "$BIN" bundle score "models/$NAME.bundle" --data "data/$NAME-heldout.h5"
fi
