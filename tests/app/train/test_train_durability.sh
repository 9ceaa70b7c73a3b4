#!/usr/bin/env bash
# Training that survives kills and full disks (issue 16): SIGKILL at random moments of a tiny `train` run
# (saving every step, so many kills land inside a save) always leaves one complete committed pair, and
# --resume continues from it bit-exactly (the final weights and optimiser state equal an uninterrupted
# run's); SIGTERM stops like Ctrl-C; a file-size limit (RLIMIT_FSIZE, SIGXFSZ ignored: what a full disk
# looks like to write()) gives one clear error, keeps the previous pair and leaves no temporary files.
set -euo pipefail
TD="$1"
PY="$2"
CHECK="$(dirname "$0")/check_run.py"
W=$(mktemp -d)
trap 'rm -rf "$W"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
RANDOM=16  # the kill moments are random but the same on every run of the test

"$TD" gen --config tiny --logs 3 --seed 3 --duration 9 --split-ratios 0.67,0.33,0 --out "$W/ds" --quiet >/dev/null
STEPS=24
common=(--config tiny --data "$W/ds" --batch 4 --warmup 2 --log-every 1 --workers 1 --threads 1 --quiet
        --val-split none --cache "$W/cache" --seed 5 --epochs 20 --max-steps $STEPS)

# The uninterrupted reference (this also fills the feature cache).
"$TD" train "${common[@]}" --out "$W/ref" --save-every 4 >/dev/null
read -r ref_step ref_sig < <("$PY" "$CHECK" "$W/ref")
[ "$ref_step" = $STEPS ] || fail "reference ended at step $ref_step"

# SIGKILL at random moments of the training loop, resuming after each.
kills=0; mid_save=0; last_step=0
for i in $(seq 1 6); do
  "$TD" train "${common[@]}" --out "$W/k" --save-every 1 --resume >/dev/null 2>"$W/k.err" &
  pid=$!
  # Once it has logged a new step (so every round makes progress), at a random moment 0-0.8 s later.
  for _ in $(seq 1 1200); do grep -q 'training tiny' "$W/k.err" 2>/dev/null && break; sleep 0.05; done
  n0=$(cat "$W/k/train.jsonl" 2>/dev/null | wc -l)
  for _ in $(seq 1 1200); do [ "$(cat "$W/k/train.jsonl" 2>/dev/null | wc -l)" -gt "$n0" ] && break; sleep 0.02; done
  sleep "0.$(( RANDOM % 8 ))$(( RANDOM % 10 ))"
  kill -KILL $pid 2>/dev/null && kills=$((kills + 1))
  wait $pid 2>/dev/null || true
  if compgen -G "$W/k/last-*" >/dev/null; then
    n=$(find "$W/k" -maxdepth 1 -name 'last-*' -type d | wc -l)
    [ "$n" -le 2 ] || fail "kill $i left $n last-* folders"
    [ "$n" = 2 ] && mid_save=$((mid_save + 1))
  fi
  if [ -L "$W/k/last" ]; then
    read -r step sig < <("$PY" "$CHECK" "$W/k") || fail "kill $i: the committed pair does not verify"
    [ "$step" -ge "$last_step" ] || fail "kill $i: committed step went back from $last_step to $step"
    last_step=$step
  fi
done
echo "durability: $kills kills ($mid_save inside a save), last committed step $last_step"
"$TD" train "${common[@]}" --out "$W/k" --save-every 1 --resume >/dev/null 2>&1 || fail "final resume failed"
read -r k_step k_sig < <("$PY" "$CHECK" "$W/k")
[ "$k_step" = $STEPS ] || fail "killed run ended at step $k_step"
[ "$k_sig" = "$ref_sig" ] || fail "killed and resumed run differs from the uninterrupted one"
[ "$(find "$W/k" -maxdepth 1 -name 'last-*' | wc -l)" = 1 ] || fail "stale last-* folders after the run"

# SIGTERM: finishes the step, commits, exits 0; resume completes bit-exactly.
"$TD" train "${common[@]}" --out "$W/t" --save-every 1000 >"$W/t.out" 2>&1 &
pid=$!
for _ in $(seq 1 600); do [ -s "$W/t/train.jsonl" ] && break; sleep 0.05; done
kill -TERM $pid
set +e; wait $pid; rc=$?; set -e
[ $rc = 0 ] || fail "SIGTERM should exit 0, got $rc"
grep -q '^interrupted at step' "$W/t.out" || fail "no 'interrupted' after SIGTERM"
read -r t_step _ < <("$PY" "$CHECK" "$W/t")
grep -q "^interrupted at step $t_step " "$W/t.out" || fail "SIGTERM committed step $t_step, not the reported one"
"$TD" train "${common[@]}" --out "$W/t" --resume >/dev/null 2>&1
read -r _ t_sig < <("$PY" "$CHECK" "$W/t")
[ "$t_sig" = "$ref_sig" ] || fail "SIGTERM-interrupted and resumed run differs"

# --save-minutes: with step-count saves off, the time-based save alone commits pairs during the run
# (12 ms here, so after every step); with both off a SIGKILL leaves nothing to resume.
for mode in minutes none; do
  flags=(--save-every 0 --save-minutes 0); [ $mode = minutes ] && flags=(--save-every 0 --save-minutes 0.0002)
  "$TD" train "${common[@]}" --out "$W/m-$mode" "${flags[@]}" >/dev/null 2>&1 &
  pid=$!
  for _ in $(seq 1 1200); do [ "$(cat "$W/m-$mode/train.jsonl" 2>/dev/null | wc -l)" -ge 4 ] && break; sleep 0.02; done
  kill -KILL $pid 2>/dev/null || fail "--save-minutes run ($mode) ended before the kill"
  wait $pid 2>/dev/null || true
  if [ $mode = minutes ]; then
    [ -L "$W/m-$mode/last" ] || fail "--save-minutes 0.0002 committed nothing before the kill"
    read -r m_step _ < <("$PY" "$CHECK" "$W/m-$mode") || fail "--save-minutes pair does not verify"
    [ "$m_step" -ge 1 ] && [ "$m_step" -lt $STEPS ] || fail "--save-minutes pair at step $m_step"
  else
    [ ! -e "$W/m-$mode/last" ] || fail "with --save-every 0 --save-minutes 0 a pair was committed before the end"
  fi
done

# A full disk: a pair committed at step 4, then a resume whose saves cannot be written.
"$TD" train "${common[@]}" --out "$W/f" --save-every 4 --max-steps 4 >/dev/null
before=$(readlink "$W/f/last")
ckpt_kb=$(( $(stat -L -c %s "$W/f/last.ckpt") / 1024 ))
limit=$(( ckpt_kb / 2 ))
set +e
( trap '' XFSZ; ulimit -f $limit; exec "$TD" train "${common[@]}" --out "$W/f" --save-every 4 --resume ) \
  >"$W/f.out" 2>"$W/f.err"
rc=$?
set -e
[ $rc = 1 ] || { cat "$W/f.err" >&2; fail "a full disk should exit 1, got $rc"; }
[ "$(grep -c 'error' "$W/f.err")" = 1 ] || { cat "$W/f.err" >&2; fail "expected one error line"; }
grep -q "cannot save the run at step 8" "$W/f.err" || { cat "$W/f.err" >&2; fail "error does not say what failed"; }
grep -q "resumable from step 4" "$W/f.err" || { cat "$W/f.err" >&2; fail "error does not name the kept step"; }
grep -qi "terminate\|c10::Error\|backtrace" "$W/f.err" && fail "raw LibTorch text in the error"
[ "$(readlink "$W/f/last")" = "$before" ] || fail "the committed pair changed"
[ -z "$(find "$W/f" -name '*.tmp.*')" ] || fail "temporary files left: $(find "$W/f" -name '*.tmp.*')"
[ "$(find "$W/f" -maxdepth 1 -name 'last-*' | wc -l)" = 1 ] || fail "an uncommitted last-* folder was left"
read -r f_step _ < <("$PY" "$CHECK" "$W/f")
[ "$f_step" = 4 ] || fail "the kept pair is at step $f_step"
"$TD" train "${common[@]}" --out "$W/f" --save-every 4 --resume >/dev/null 2>&1
read -r _ f_sig < <("$PY" "$CHECK" "$W/f")
[ "$f_sig" = "$ref_sig" ] || fail "the run resumed after the full disk differs"
echo "train durability OK"
