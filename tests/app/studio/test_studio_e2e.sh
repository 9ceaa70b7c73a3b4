#!/usr/bin/env bash
# End-to-end `trajdiff studio` on a generated tiny dataset with an untrained tiny model: a real
# GLFW window under xvfb-run takes X key presses from xdotool (Right Right Left: scene 1; Down:
# step 2 of 3), exits cleanly, and its screenshot matches the golden image; a corrupt checkpoint,
# a config mismatch and a dataset without sensor files each show an error and exit 0.
# TD_UPDATE_GOLDENS=1 rewrites the golden.
set -euo pipefail
BIN="$1"
GOLDEN_DIR="$2"
WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
command -v xvfb-run > /dev/null || fail "xvfb-run missing (scripts/install-deps.sh)"
command -v xdotool > /dev/null || fail "xdotool missing (scripts/install-deps.sh)"

"$BIN" gen --out "$WORK/data" --logs 1 --seed 5 --config tiny --duration 8 --split-ratios 1,0,0 --quiet > /dev/null
BASE=(--data "$WORK/data" --random-init tiny --k 4 --steps 3 --size 1024x640 --settings-dir "$WORK/cfg")

cat > "$WORK/inner.sh" <<INNER
set -euo pipefail
printf 'settle\ntouch $WORK/ready\nwait-file $WORK/go 60\nwait 3\nsettle\nwait 3\nscreenshot $WORK/shot.png\nquit\n' > "$WORK/s.txt"
"$BIN" studio ${BASE[*]} --backend glfw --script "$WORK/s.txt" --dump-state "$WORK/state.json" > "$WORK/out.txt" 2>&1 &
PID=\$!
for i in \$(seq 1 600); do [ -e "$WORK/ready" ] && break; sleep 0.1; done
[ -e "$WORK/ready" ] || { echo "studio never became ready"; kill \$PID; exit 1; }
WID=\$(xdotool search --name "TrajDiff Studio" | head -1)
xdotool windowfocus \$WID || true
xdotool mousemove --window \$WID 500 300
sleep 0.3
for k in Right Right Left Down; do xdotool keydown \$k; sleep 0.15; xdotool keyup \$k; sleep 0.4; done
touch "$WORK/go"
wait \$PID
INNER
xvfb-run -a -s "-screen 0 1024x640x24" bash "$WORK/inner.sh" || fail "studio under xvfb failed: $(cat "$WORK/out.txt")"
python3 - "$WORK/state.json" <<'PY' || fail "state after key presses: $(cat "$WORK/state.json")"
import json, sys
s = json.load(open(sys.argv[1]))
assert s["backend"] == "glfw", s["backend"]
assert s["scene_index"] == 1, s["scene_index"]
assert s["num_steps"] == 3 and s["step"] == 2, (s["num_steps"], s["step"])
assert s["errors"] == [], s["errors"]
PY
[ -s "$WORK/cfg/imgui.ini" ] && [ -s "$WORK/cfg/studio.json" ] || fail "layout/settings not persisted"
GOLDEN="$GOLDEN_DIR/studio_e2e.png"
if [ -n "${TD_UPDATE_GOLDENS:-}" ] || [ ! -e "$GOLDEN" ]; then
  mkdir -p "$GOLDEN_DIR"; cp "$WORK/shot.png" "$GOLDEN"; echo "golden written: $GOLDEN"
else
  # Pixels that differ by more than 20 % (the status bar's timings change run to run).
  DIFF=$(compare -metric AE -fuzz 20% "$WORK/shot.png" "$GOLDEN" null: 2>&1 || true)
  [ "${DIFF%%.*}" -lt 6500 ] 2>/dev/null || fail "screenshot differs from the golden in $DIFF pixels"
fi

# Bad input while running: each shows an error and the app exits 0.
echo "garbage" > "$WORK/bad.pt"
printf 'settle\nwait 2\nquit\n' > "$WORK/q.txt"
"$BIN" studio "${BASE[@]}" --backend osmesa --ckpt "$WORK/bad.pt" --ckpt random-init:small --script "$WORK/q.txt" --dump-state "$WORK/bad.json" > /dev/null 2>&1 \
  || fail "bad checkpoint / config mismatch: non-zero exit"
grep -q "does not load" "$WORK/bad.json" || fail "no error for the corrupt checkpoint"
grep -q "config mismatch" "$WORK/bad.json" || fail "no error for the config mismatch"
find "$WORK/data" -name '*.jpg' -delete
"$BIN" studio "${BASE[@]}" --backend osmesa --script "$WORK/q.txt" --dump-state "$WORK/nosensor.json" > /dev/null 2>&1 \
  || fail "missing sensor files: non-zero exit"
grep -q "scene " "$WORK/nosensor.json" || fail "no error for the missing sensor files: $(cat "$WORK/nosensor.json")"
"$BIN" studio --data "$WORK/nothing-here" --backend osmesa --no-settings --script "$WORK/q.txt" --dump-state "$WORK/nodata.json" > /dev/null 2>&1 \
  || fail "missing dataset: non-zero exit"
grep -q "does not open" "$WORK/nodata.json" || fail "no error for the missing dataset"
echo "studio e2e: ok"
