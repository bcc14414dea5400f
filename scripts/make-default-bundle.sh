#!/usr/bin/env bash
# Builds models/default.bundle from models/default.recipe when it is missing: simulates the
# recipe's dataset (data/default.h5, resumable) and trains the bundle. Needs a build (scripts/build.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
# shellcheck disable=SC1091
source <(grep -E '^[A-Z_]+=' models/default.recipe)
BIN=build/bin/astroconv
mkdir -p data
if [ ! -f models/default.bundle ]; then
  "$BIN" simulate --layout "$LAYOUT" --scenario "$SCENARIO" --runs "$RUNS" --seed "$SEED" --out data/default.h5 --resume
  "$BIN" train --data data/default.h5 --hyper "$HYPER" --out models/default.bundle
fi
"$BIN" bundle inspect models/default.bundle
