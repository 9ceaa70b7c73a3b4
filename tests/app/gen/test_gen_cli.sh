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
"$BIN" gen --out "$WORK/x" --logs 1 --seed 1 --split-ratios 1,nan,1 2>/dev/null; [ $? -eq 2 ] || fail "a NaN ratio should exit 2"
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

# ---- bad inputs and faults (issue 16) ----
# A --logs beyond the range is a usage error naming the range, not std::bad_alloc.
set +e
"$BIN" gen --out "$WORK/big" --logs 99999999999 --seed 1 --config tiny 2> "$WORK/err.txt"; rc=$?
set -e
[ $rc -eq 2 ] || fail "--logs 99999999999 should exit 2, got $rc"
grep -q -- "--logs must be in \[1, 100000\]" "$WORK/err.txt" || fail "range message: $(cat "$WORK/err.txt")"
! grep -q bad_alloc "$WORK/err.txt" || fail "bad_alloc leaked: $(cat "$WORK/err.txt")"

# A folder that is not a dataset of gen's: refused, and nothing in it is deleted.
mkdir -p "$WORK/foreign/log_0001"
echo "my notes" > "$WORK/foreign/log_0001/notes.txt"
set +e
"$BIN" gen --out "$WORK/foreign" "${ARGS[@]}" 2> "$WORK/err.txt"; rc=$?
set -e
[ $rc -eq 2 ] || fail "a foreign --out should exit 2, got $rc"
grep -q "has no dataset.json" "$WORK/err.txt" || fail "foreign folder message: $(cat "$WORK/err.txt")"
[ "$(cat "$WORK/foreign/log_0001/notes.txt")" = "my notes" ] || fail "gen deleted foreign content"

# dataset.json lost, logs present: another seed must not adopt the logs (nor may the same seed).
cp -r "$WORK/a" "$WORK/c"
rm "$WORK/c/dataset.json"
for seed in 12 11; do
  set +e
  "$BIN" gen --out "$WORK/c" --logs 3 --seed $seed --config tiny --duration 8 --split-ratios 1,1,1 --quiet 2>/dev/null; rc=$?
  set -e
  [ $rc -eq 2 ] || fail "logs without dataset.json adopted by seed $seed (exit $rc)"
done
[ ! -e "$WORK/c/dataset.json" ] || fail "a refused run wrote dataset.json"
# Another preset into a finished dataset: refused.
set +e
"$BIN" gen --out "$WORK/a" --logs 3 --seed 11 --config small --duration 8 --split-ratios 1,1,1 --quiet 2>/dev/null; rc=$?
set -e
[ $rc -eq 2 ] || fail "another --config into a dataset should exit 2, got $rc"

# A finished log (log.json present) with a missing and a truncated sensor file is redone, not kept.
cp -r "$WORK/a" "$WORK/d"
rm "$(find "$WORK/d/log_0001/cams/CAM_F0" -name '*.jpg' | head -1)"
J=$(find "$WORK/d/log_0002/cams/CAM_R0" -name '*.jpg' | head -1)
head -c 100 "$J" > "$J.cut" && mv "$J.cut" "$J"
"$BIN" gen --out "$WORK/d" "${ARGS[@]}" > "$WORK/d.txt" 2> "$WORK/d.err"
grep -q "1 kept from an earlier run" "$WORK/d.txt" || fail "broken logs were kept: $(cat "$WORK/d.txt")"
grep -q "redoing log_0001" "$WORK/d.err" || fail "no warning for the broken log_0001"
diff -r "$WORK/a" "$WORK/d" > /dev/null || fail "redone logs differ from a clean run"

# Two gens into one --out at once: the second fails naming the first (its pid), the first completes
# and its dataset is byte-identical to a clean run.
"$BIN" gen --out "$WORK/e" "${ARGS[@]}" > "$WORK/e1.txt" 2>&1 &
FIRST=$!
for _ in $(seq 1 400); do [ -d "$WORK/e/log_0000" ] && break; sleep 0.05; done
[ -d "$WORK/e/log_0000" ] || fail "the first gen did not start"
# Pause the first gen (it keeps its lock) so the second always meets it running, however fast gen is.
kill -STOP $FIRST
set +e
"$BIN" gen --out "$WORK/e" "${ARGS[@]}" > /dev/null 2> "$WORK/e2.err"; rc=$?
kill -CONT $FIRST
wait $FIRST; rc1=$?
set -e
[ $rc -eq 1 ] || fail "a second concurrent gen should exit 1, got $rc ($(cat "$WORK/e2.err"))"
grep -q "in use by another trajdiff process (pid $FIRST: .*gen --out $WORK/e" "$WORK/e2.err" \
  || fail "the lock message does not name the holder: $(cat "$WORK/e2.err")"
[ $rc1 -eq 0 ] || fail "the first gen failed: $(cat "$WORK/e1.txt")"
diff -r "$WORK/a" "$WORK/e" > /dev/null || fail "the first gen's dataset is incomplete"
echo "gen CLI OK"
