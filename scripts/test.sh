#!/usr/bin/env bash
# Installs the dependencies, builds, and runs the whole test suite (ctest: GoogleTest unit tests
# and the end-to-end CLI tests). This is the README's test command and what .ci/run runs.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
bash scripts/build.sh
ctest --test-dir build --output-on-failure -j "$(nproc)"
