#!/usr/bin/env bash
# The main job on the embedded demo: installs what it needs, builds trajdiff, generates the demo dataset
# on first use (deterministic), then opens the workstation — or, with no display, renders the demo figure
# headless and prints its path.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release > /dev/null
cmake --build build -j"${TD_JOBS:-2}" --target trajdiff
exec ./build/app/trajdiff demo "$@"
