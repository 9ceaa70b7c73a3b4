#!/usr/bin/env bash
# End-to-end `trajdiff gen`: bad usage exits 2, same seed gives the same bytes, an interrupted run
# resumes (finished logs kept, a partial log redone) to the same bytes, the dataset reads back.
set -euo pipefail
BIN="$1"
WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

set +e
"$BIN" gen --out "$WORK/x" --logs 0 --seed 1 2>/dev/null; [ $? -eq 2 ] || fail "--logs 0 should exit 2"
"$BIN" gen --out "$WORK/x" --logs 1 --seed 1 --config huge 2>/dev/null; [ $? -eq 2 ] || fail "bad --config should exit 2"
"$BIN" gen --out "$WORK/x" --logs 1 --seed 1 --split-ratios 1,2 2>/dev/null; [ $? -eq 2 ] || fail "bad ratios should exit 2"
set -e

ARGS=(--logs 3 --seed 11 --config tiny --duration 8 --split-ratios 1,1,1 --quiet)
"$BIN" gen --out "$WORK/a" "${ARGS[@]}" > "$WORK/a.txt"
"$BIN" gen --out "$WORK/b" "${ARGS[@]}" > /dev/null
diff -r "$WORK/a" "$WORK/b" > /dev/null || fail "same seed produced different bytes"
grep -q "log scenarios:" "$WORK/a.txt" || fail "no scenario statistics printed"
grep -q '"scenario_mix"' "$WORK/a/dataset.json" || fail "no scenario mix in dataset.json"
for s in train val test; do [ -s "$WORK/a/splits/$s.txt" ] || fail "empty split $s"; done
N=$(find "$WORK/a/log_0000/cams/CAM_F0" -name '*.jpg' | wc -l); [ "$N" -eq 17 ] || fail "expected 17 frames, got $N"

# Simulate an interruption: log_0001 lost its log.json and a camera file, a stray temp file remains.
rm "$WORK/b/log_0001/log.json"
rm "$(find "$WORK/b/log_0001/cams/CAM_L0" -name '*.jpg' | head -1)"
touch "$WORK/b/log_0001/lidar/x.bin.tmp.123.0"
KEEP=$(stat -c %Y "$WORK/b/log_0000/log.json")
"$BIN" gen --out "$WORK/b" "${ARGS[@]}" > "$WORK/b.txt"
grep -q "2 kept from an earlier run" "$WORK/b.txt" || fail "finished logs were not kept"
[ "$(stat -c %Y "$WORK/b/log_0000/log.json")" = "$KEEP" ] || fail "finished log was rewritten"
diff -r "$WORK/a" "$WORK/b" > /dev/null || fail "resumed run differs from a clean run"

set +e
"$BIN" gen --out "$WORK/b" --logs 3 --seed 12 --config tiny --duration 8 --split-ratios 1,1,1 --quiet 2>/dev/null
[ $? -eq 2 ] || fail "resuming with another seed should be refused"
set -e
echo "gen CLI OK"
