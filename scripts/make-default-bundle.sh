#!/usr/bin/env bash
# Builds models/default.bundle from models/default.recipe when it is missing (scripts/make-bundle.sh
# default): simulates the recipe's dataset (data/default.h5, resumable) and trains the bundle.
# Needs a build (scripts/build.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
exec bash scripts/make-bundle.sh default
