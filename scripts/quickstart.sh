#!/usr/bin/env bash
# The README's first command: installs the dependencies, builds, and runs the main job on the
# embedded default: a 200-run constrained dataset on the default 487-robot layout
# (data/default.h5), then prints its summary. Running it again reuses the finished file.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh
mkdir -p data
build/bin/astroconv simulate --scenario constrained --runs 200 --seed 1 --out data/default.h5 --resume
build/bin/astroconv dataset summary data/default.h5
