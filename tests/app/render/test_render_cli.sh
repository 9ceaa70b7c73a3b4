#!/usr/bin/env bash
# End-to-end `trajdiff render` on a generated tiny dataset with a random-init tiny model: bad input
# (unknown view, unknown token, a checkpoint that does not load) gives one line and exit 1; a figure,
# a recipe-reproduced figure, a worst-N batch and a denoising video are written.
set -euo pipefail
BIN="$1"
WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

"$BIN" gen --out "$WORK/data" --logs 1 --seed 5 --config tiny --duration 8 --split-ratios 1,0,0 --quiet > /dev/null
TOKEN=$(head -1 "$WORK/data/splits/train.txt")
TOKEN2=$(sed -n 2p "$WORK/data/splits/train.txt")
[ -n "$TOKEN" ] && [ -n "$TOKEN2" ] || fail "the generated dataset has fewer than two scenes"
BASE=(--random-init tiny --data "$WORK/data" --k 4 --steps 3 --seed 2 --size 320x200)

expect_one_line_exit1() {  # what, then the command
  local what="$1"; shift
  set +e; "$@" > /dev/null 2> "$WORK/err.txt"; local rc=$?; set -e
  [ $rc -eq 1 ] || fail "$what: exit $rc, expected 1 ($(cat "$WORK/err.txt"))"
  [ "$(grep -c . "$WORK/err.txt")" -eq 1 ] || fail "$what: expected one line on stderr, got: $(cat "$WORK/err.txt")"
}
expect_one_line_exit1 "unknown view" "$BIN" render "${BASE[@]}" --token "$TOKEN" --view bogus --out "$WORK/x.png"
grep -q "unknown view 'bogus'" "$WORK/err.txt" || fail "unknown view message: $(cat "$WORK/err.txt")"
expect_one_line_exit1 "unknown token" "$BIN" render "${BASE[@]}" --token ffffffffffffffff --view bev --out "$WORK/x.png"
grep -q "token 'ffffffffffffffff' is not in" "$WORK/err.txt" || fail "unknown token message: $(cat "$WORK/err.txt")"
echo "not a checkpoint" > "$WORK/bad.pt"
expect_one_line_exit1 "bad checkpoint" "$BIN" render --ckpt "$WORK/bad.pt" --data "$WORK/data" --token "$TOKEN" --out "$WORK/x.png"
grep -q "bad.pt' does not load" "$WORK/err.txt" || fail "bad checkpoint message: $(cat "$WORK/err.txt")"
[ ! -e "$WORK/x.png" ] || fail "a failed run left an output file"
set +e; "$BIN" render "${BASE[@]}" --token "$TOKEN" --size 12 --out "$WORK/x.png" 2>/dev/null; rc=$?; set -e
[ $rc -eq 2 ] || fail "bad --size should exit 2, got $rc"
set +e; "$BIN" render "${BASE[@]}" --token "$TOKEN" --video "$WORK/f.mp4" --fps 0 2>"$WORK/err.txt"; rc=$?; set -e
[ $rc -eq 2 ] && grep -q -- "--fps must be in (0, 240]" "$WORK/err.txt" || fail "--fps 0: exit $rc, $(cat "$WORK/err.txt")"

# A figure, its saved recipe, and the same figure redone from the recipe alone: identical bytes.
"$BIN" render "${BASE[@]}" --token "$TOKEN" --view cameras,bev --out "$WORK/a.png" --save-recipe "$WORK/r.json" > /dev/null
[ -s "$WORK/a.png" ] || fail "no figure written"
python3 -c "import sys; d=open(sys.argv[1],'rb').read(24); assert d[:8]==b'\x89PNG\r\n\x1a\n'; import struct; w,h=struct.unpack('>II', d[16:24]); assert (w,h)==(320,200), (w,h)" "$WORK/a.png" \
  || fail "a.png is not a 320x200 PNG"
sed "s#$WORK/a.png#$WORK/b.png#" "$WORK/r.json" > "$WORK/r2.json"
"$BIN" render --recipe "$WORK/r2.json" > /dev/null
cmp -s "$WORK/a.png" "$WORK/b.png" || fail "the recipe did not reproduce the figure"

# Worst-2 batch from an eval CSV: one file per token, named after it.
printf 'token,valid,score\n%s,True,0.9\n%s,True,0.2\n' "$TOKEN" "$TOKEN2" > "$WORK/eval.csv"
"$BIN" render "${BASE[@]}" --worst 2 --eval-csv "$WORK/eval.csv" --view heatmap --out "$WORK/w.png" > "$WORK/list.txt"
[ -s "$WORK/w_$TOKEN.png" ] && [ -s "$WORK/w_$TOKEN2.png" ] || fail "batch files missing: $(cat "$WORK/list.txt")"
[ "$(head -1 "$WORK/list.txt")" = "$WORK/w_$TOKEN2.png" ] || fail "worst scene not first: $(cat "$WORK/list.txt")"

# Denoising video: 3 steps + the start = 4 frames.
"$BIN" render "${BASE[@]}" --token "$TOKEN" --view filmstrip --video "$WORK/v.mp4" > /dev/null
[ -s "$WORK/v.mp4" ] || fail "no video written"

# A video write that fails (here: a 16 KiB file size limit, as a full disk would) is an error, and
# the good video from before stays as it was, with no temp file left (issue 16: it was reported as
# "wrote ... (N frames)" with exit 0 and the corrupt file replaced the good one).
cp "$WORK/v.mp4" "$WORK/v_good.mp4"
set +e
( trap '' XFSZ; ulimit -f 16; exec "$BIN" render "${BASE[@]}" --token "$TOKEN" --steps 6 --view panel-grid --size 640x400 \
    --video "$WORK/v.mp4" ) > /dev/null 2> "$WORK/err.txt"
rc=$?
set -e
[ $rc -eq 1 ] || fail "a failed video write should exit 1, got $rc ($(cat "$WORK/err.txt"))"
grep -q "v.mp4: .*nothing was replaced" "$WORK/err.txt" || fail "failed video message: $(cat "$WORK/err.txt")"
! grep -q "wrote" "$WORK/err.txt" || fail "a failed video was reported as written"
cmp -s "$WORK/v.mp4" "$WORK/v_good.mp4" || fail "the failed write replaced the previous video"
[ -z "$(find "$WORK" -name '.tmp_*')" ] || fail "a temp video was left behind: $(find "$WORK" -name '.tmp_*')"
echo "render CLI: ok"
