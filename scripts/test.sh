#!/usr/bin/env bash
# Installs what is missing, builds, and runs the whole CTest suite (lavapipe, validation on).
#   scripts/test.sh              all tests
#   scripts/test.sh -L fast      only tests labelled "fast" (any ctest arguments pass through)
#   scripts/test.sh -L discrete  only the rerun with EPC_MEMORY=discrete (staging as on a GPU)
#   scripts/test.sh -LE discrete the suite without that rerun
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
bash scripts/build.sh
BUILD_DIR=${EPC_BUILD_DIR:-build}
cd "$BUILD_DIR"
ctest --output-on-failure --timeout 900 -j "$(nproc)" "$@"
