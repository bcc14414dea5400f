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
POOL_ROWS="" POOL_WEIGHT=1 POOL_SIGMA="" POOL_OMEGA1="" POOL_SEED=""
# shellcheck disable=SC1090
source <(grep -E '^[A-Z_]+=' "$RECIPE")
RUNS="${RUNS_OVERRIDE:-$RUNS}"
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
if [ -n "$CLIP" ]; then FEATURE_FLAGS+=(--clearance-clip "$CLIP"); fi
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
if [ -n "$TEACHER" ]; then BUNDLE_KEYS+=("teacher $TEACHER_SUM" "$TEACHER_C" "$TEACHER_EPSILON"); fi
if [ -n "$POOL_SUM" ]; then BUNDLE_KEYS+=("pool $POOL_SUM" "$POOL_WEIGHT"); fi
BUNDLE_SUM=$(printf '%s\n' "${BUNDLE_KEYS[@]}" | cat - "$HYPER" | sha256sum | cut -c1-16)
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
  "$BIN" train --data "data/$NAME.h5" --hyper "$HYPER" "${FEATURE_FLAGS[@]}" "${NAME_FLAGS[@]}" "${TEACHER_FLAGS[@]}" --out "models/$NAME.bundle"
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
