#!/usr/bin/env bash
# The sanitizer stage of scripts/test.sh (docs/reliability.md, "Sanitizers and CI"): builds the
# tree with AddressSanitizer + UndefinedBehaviorSanitizer (-DEPC_SANITIZE=ON, Debug at -O1:
# assertions on, readable stacks, a quicker build than -O3) into build-asan/ and runs the tests
# labelled "sanitize": the CPU-only suites whole and a subset of the device suites on lavapipe.
# Only the executables holding those tests are built (target epc_sanitize_tests).
#   scripts/sanitize.sh              build and run
#   scripts/sanitize.sh -R Context   ctest arguments pass through (added to -L sanitize)
# The sanitizer options (ASAN_/LSAN_/UBSAN_OPTIONS) are in each test's environment
# (tests/CMakeLists.txt); a finding fails its test.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${EPC_SANITIZE_BUILD_DIR:-build-asan}
cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=Debug -DCMAKE_CXX_FLAGS_DEBUG="-O1 -g" -DEPC_SANITIZE=ON
cmake --build "$BUILD_DIR" -j "$(nproc)" --target epc_sanitize_tests
cd "$BUILD_DIR"
ctest --output-on-failure --timeout 900 -j "$(nproc)" -L sanitize "$@"
