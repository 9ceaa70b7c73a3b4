#!/usr/bin/env bash
# Builds the libFuzzer targets (clang, ASan + UBSan) in build-fuzz/ and runs each one for a bounded
# time on a scratch copy of its seed corpus; exits non-zero on the first crash, leak, sanitizer report
# or uncaught exception (the crashing input is kept in build-fuzz/artifacts/). One input running past
# 60 s is a hang (the bound is loose: a loaded 2-core machine stalls ASan runs for seconds).
#   bash tests/fuzz/run.sh                 every target, TD_FUZZ_SECONDS (default 20) each
#   TD_FUZZ_RUNS=1000000 bash tests/fuzz/run.sh fuzz_pcd   a fixed number of executions instead
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/../.." && pwd)"
BUILD="${TD_FUZZ_BUILD:-$ROOT/build-fuzz}"
SECONDS_EACH="${TD_FUZZ_SECONDS:-20}"
command -v clang++ >/dev/null || { echo "run.sh: clang++ not found (scripts/install-deps.sh installs clang)" >&2; exit 1; }
GEN=(); command -v ninja >/dev/null && GEN=(-G Ninja)
[ -f "$BUILD/CMakeCache.txt" ] || cmake -S "$ROOT/tests/fuzz" -B "$BUILD" "${GEN[@]}" -DCMAKE_CXX_COMPILER=clang++ >/dev/null
cmake --build "$BUILD" -j"${TD_JOBS:-2}"
mkdir -p "$BUILD/artifacts"
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
  for src in "$ROOT"/tests/fuzz/fuzz_*.cpp; do targets+=("$(basename "$src" .cpp)"); done
fi
for t in "${targets[@]}"; do
  work="$(mktemp -d)"
  seeds="$ROOT/tests/fuzz/corpus/$t"
  [ -d "$seeds" ] || { echo "run.sh: no seed corpus $seeds" >&2; exit 1; }
  limit=(-max_total_time="$SECONDS_EACH")
  [ -n "${TD_FUZZ_RUNS:-}" ] && limit=(-runs="$TD_FUZZ_RUNS")
  echo "fuzz: $t (${TD_FUZZ_RUNS:-${SECONDS_EACH} s})" >&2
  # New inputs go to the scratch corpus (first folder), never into the committed seeds.
  if ! "$BUILD/$t" "$work" "$seeds" "${limit[@]}" -rss_limit_mb=2048 -timeout=60 -max_len=65536 \
      -artifact_prefix="$BUILD/artifacts/$t-" -print_final_stats=1 > "$BUILD/$t.log" 2>&1; then
    tail -40 "$BUILD/$t.log" >&2
    echo "fuzz: $t FAILED (input kept under $BUILD/artifacts/)" >&2
    rm -rf "$work"
    exit 1
  fi
  grep -E "stat::number_of_executed_units|stat::peak_rss_mb" "$BUILD/$t.log" | sed "s/^/  $t /" >&2
  rm -rf "$work"
done
echo "fuzz: all ${#targets[@]} targets ran without a finding" >&2
