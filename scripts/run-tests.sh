#!/usr/bin/env bash
# Builds everything from scratch-or-incrementally in ./build and runs the whole test suite (ctest).
# Installs its Debian packages first (idempotent). Usage: bash scripts/run-tests.sh [ctest args…]
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
JOBS="${TD_JOBS:-2}"
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release
cmake --build build -j"$JOBS"
cd build
# Tests that need a real window start their own Xvfb (xvfb-run) — nothing else needs a display.
ctest --output-on-failure --timeout 900 -j1 "$@"
cd ..
# libFuzzer targets (tests/fuzz, a clang build of its own): each runs a bounded time and any crash fails.
TD_FUZZ_SECONDS="${TD_FUZZ_SECONDS:-15}" bash tests/fuzz/run.sh
