#!/usr/bin/env bash
# Installs what is missing, builds, and runs the whole CTest suite (lavapipe, validation on);
# then, on a full run, the sanitizer stage (scripts/sanitize.sh: ASan + UBSan build in
# build-asan/, the tests labelled "sanitize"; docs/reliability.md, "Sanitizers and CI").
#   scripts/test.sh              all tests, then the sanitizer stage
#   scripts/test.sh -L fast      only tests labelled "fast" (any ctest arguments pass through;
#                                with arguments the sanitizer stage is skipped)
#   scripts/test.sh -L discrete  only the rerun with EPC_MEMORY=discrete (staging as on a GPU)
#   scripts/test.sh -LE discrete the suite without that rerun
#   EPC_SANITIZE_STAGE=0 scripts/test.sh   a full run without the sanitizer stage (=1: with it
#                                          even when arguments are given)
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
bash scripts/build.sh
BUILD_DIR=${EPC_BUILD_DIR:-build}
(cd "$BUILD_DIR" && ctest --output-on-failure --timeout 900 -j "$(nproc)" "$@")

full_run=$([ $# -eq 0 ] && echo 1 || echo 0)
if [ "${EPC_SANITIZE_STAGE:-$full_run}" != 0 ]; then
  bash scripts/sanitize.sh
fi

# ---- Fuzz smoke goes here, after the sanitizer stage: scripts/fuzz.sh --smoke (every fuzz
# target a few seconds on its seed corpus), called once that script exists. ----
if [ -f scripts/fuzz.sh ] && [ "$full_run" = 1 ]; then
  bash scripts/fuzz.sh --smoke
fi
