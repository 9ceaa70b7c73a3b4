#!/usr/bin/env bash
# A/B of two bench_model builds on the same machine in the same minutes: rounds alternate the builds so
# drift in the machine's speed hits both. Usage:
#   scripts/bench-ab.sh OLD_BENCH NEW_BENCH [FILTER] [ROUNDS]
# Building an older commit's bench beside this checkout:
#   git worktree add /tmp/old <commit> && cmake -S /tmp/old -B /tmp/old/build -G Ninja \
#     -DCMAKE_BUILD_TYPE=Release && cmake --build /tmp/old/build -j2 --target bench_model
#   scripts/bench-ab.sh /tmp/old/build/tests/bench/model/bench_model build/tests/bench/model/bench_model
set -euo pipefail
old="${1:?old bench_model binary}"
new="${2:?new bench_model binary}"
filter="${3:-DitStep|DenoiseLoop|Plan}"
rounds="${4:-2}"
for bin in "$old" "$new"; do
  [ -x "$bin" ] || { echo "bench-ab: $bin is not an executable" >&2; exit 2; }
done
for r in $(seq 1 "$rounds"); do
  for v in old new; do
    bin="$old"; [ "$v" = new ] && bin="$new"
    echo "== round $r $v ($(uptime | sed 's/.*load/load/'))"
    "$bin" --benchmark_filter="$filter" --benchmark_repetitions=3 --benchmark_report_aggregates_only=true 2>&1 |
      grep median
  done
done
