#!/usr/bin/env bash
# The README's first command: installs the dependencies, builds, and runs the main job on the
# embedded default: the default dataset (1,000 constrained runs on the 487-robot layout,
# data/default.h5) and the default model bundle trained from it (models/default.bundle), then
# their summaries. Running it again reuses what is already there.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh
bash scripts/make-default-bundle.sh
build/bin/astroconv dataset summary data/default.h5
