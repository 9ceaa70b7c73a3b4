#!/usr/bin/env bash
# Tests scripts/recipe.sh's training functions with a stand-in for the trajdiff binary (TD): the flags
# each stage passes to `train`, and that a training stopped by Ctrl-C or SIGTERM (which `train` reports
# as "interrupted at step N" and exit 0) or one that fails stops the recipe instead of letting it go on.
set -uo pipefail
HERE="$(cd "$(dirname "$0")" && pwd)"
W=$(mktemp -d)
trap 'rm -rf "$W"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

# The stand-in: records its arguments, prints the summary FAKE_MODE asks for, exits FAKE_RC.
cat > "$W/td" <<'EOS'
#!/usr/bin/env bash
echo "$@" >> "$FAKE_ARGS"
case "$FAKE_MODE" in
  finished) echo "finished at step 12 (12 this run, 2 epochs), last loss 0.5, 10 samples/s" ;;
  interrupted) echo "interrupted at step 5 (5 this run, 0 epochs), last loss 0.9, 10 samples/s" ;;
  failed) echo "trajdiff train: error: data/dataset.json: missing" >&2 ;;
esac
echo "checkpoint: run/last.ckpt"
exit "${FAKE_RC:-0}"
EOS
chmod +x "$W/td"
export FAKE_ARGS="$W/args"
TD="$W/td"
# shellcheck source=../../scripts/recipe.sh
source "$HERE/../../scripts/recipe.sh"

FAKE_MODE=finished FAKE_RC=0 recipe_stage1 data run1 --ablation no-trajbev > "$W/out" 2> "$W/err"
rc=$?
[ $rc = 0 ] || fail "a finished stage 1 should return 0, got $rc"
grep -q '^finished at step 12' "$W/out" || fail "stage 1 should pass on train's summary"
args=$(tail -1 "$FAKE_ARGS")
for want in "train --config small --data data --out run1" "--epochs 6" "--lr 6e-4" "--resume" "--ablation no-trajbev"; do
  [[ "$args" == *"$want"* ]] || fail "stage 1 did not pass '$want': $args"
done

FAKE_MODE=finished FAKE_RC=0 recipe_stage2 run1/last.ckpt ft run2 > /dev/null 2>&1 || fail "a finished stage 2 should return 0"
args=$(tail -1 "$FAKE_ARGS")
for want in "train --from run1/last.ckpt --data ft" "--train-split train.curated" "--val-split val.curated" \
            "--epochs 33" "--lr 3e-4" "--out run2" "--resume"; do
  [[ "$args" == *"$want"* ]] || fail "stage 2 did not pass '$want': $args"
done

FAKE_MODE=interrupted FAKE_RC=0 recipe_stage2 run1/last.ckpt ft run2 > "$W/out" 2> "$W/err"
rc=$?
[ $rc = 3 ] || fail "an interrupted stage 2 (train exits 0) should return 3, got $rc"
grep -q 'run the script again' "$W/err" || fail "an interrupted stage should say how to go on"
grep -q '^interrupted at step 5' "$W/out" || fail "the interrupted summary should still be shown"

FAKE_MODE=failed FAKE_RC=1 recipe_stage1 data run1 > /dev/null 2> "$W/err"
rc=$?
[ $rc = 1 ] || fail "a failed training should return its status 1, got $rc"
grep -q 'dataset.json' "$W/err" || fail "a failed training's error should reach stderr"

# Under set -e (as train-demo.sh and paper-tables.sh run it) an interrupted stage ends the script there.
out=$(FAKE_MODE=interrupted bash -c "set -euo pipefail; TD='$W/td'; source '$HERE/../../scripts/recipe.sh';
  recipe_stage1 data run1 > /dev/null 2>&1; echo went-on")
rc=$?
[ $rc = 3 ] && [ -z "$out" ] || fail "under set -e the script should stop at an interrupted stage (rc $rc, '$out')"
echo "recipe OK"
