#!/usr/bin/env bash
# Configures and builds everything into build/ (programs in build/bin/). The same commands the
# README, CI and docker/Dockerfile use. Set ASTROCONV_WERROR=ON to make warnings errors.
set -euo pipefail
cd "$(dirname "$0")/.."
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DASTROCONV_WERROR="${ASTROCONV_WERROR:-OFF}"
cmake --build build
