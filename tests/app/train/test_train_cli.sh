#!/usr/bin/env bash
# End-to-end test of `trajdiff train`: a run on a generated tiny dataset, its files, resume, Ctrl-C
# (SIGINT saves and exits 0), ablation/variant flags and bad usage (exit 2).
set -euo pipefail
TD="$1"
PY="${2:-/usr/bin/python3}"  # a Python with torch, for the --init state_dicts
W=$(mktemp -d)
trap 'rm -rf "$W"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
# interrupt_when_training PID RUN: once RUN/train.jsonl has a line, one SIGINT to PID; its exit code in rc.
interrupt_when_training() {
  for _ in $(seq 1 600); do
    [ -s "$2/train.jsonl" ] && break
    sleep 0.1
  done
  kill -INT "$1"
  set +e
  wait "$1"; rc=$?
  set -e
}

"$TD" gen --config tiny --logs 3 --seed 3 --duration 9 --split-ratios 0.67,0.33,0 --out "$W/ds" --quiet >/dev/null

common=(--config tiny --data "$W/ds" --batch 4 --warmup 2 --log-every 1 --workers 1 --threads 1 --quiet)
"$TD" train "${common[@]}" --out "$W/run" --epochs 2 --max-steps 3 >"$W/out1.txt"
for f in last.ckpt last.state train.jsonl config.json command.txt; do
  [ -s "$W/run/$f" ] || fail "missing RUN/$f"
done
[ "$(grep -c '"loss"' "$W/run/train.jsonl")" = 3 ] || fail "expected 3 training log lines"
grep -q '"samples_per_s"' "$W/run/train.jsonl" || fail "no samples_per_s in the log"
# Every logged step carries the two loss terms' gradient norms and shares, and the step's phase times.
[ "$(grep -c '"grad_share_bev"' "$W/run/train.jsonl")" = 3 ] || fail "expected grad_share_bev on 3 log lines"
grep -q '"grad_norm_diffusion_shared"' "$W/run/train.jsonl" || fail "no grad_norm_diffusion_shared"
grep -q '"ms_backward"' "$W/run/train.jsonl" || fail "no ms_backward phase time"
grep -q '"focal_reduction": *"mean"' "$W/run/config.json" || fail "the tiny preset's focal reduction is not mean"
grep -q "trajdiff train --config tiny" "$W/run/command.txt" || fail "command.txt lacks the command"
[ -d "$W/ds/.cache/tiny" ] || fail "no feature cache in DATA/.cache/tiny"

# Resume to the end of epoch 2: the log continues at step 4 and ends with validation lines.
"$TD" train "${common[@]}" --out "$W/run" --epochs 2 --resume >"$W/out2.txt"
grep -q '"step":4,' "$W/run/train.jsonl" || fail "resume did not continue at step 4"
grep -q '"val_loss"' "$W/run/train.jsonl" || fail "no validation line"
[ -s "$W/run/best.ckpt" ] || fail "no best.ckpt"
[ "$(wc -l <"$W/run/command.txt")" = 2 ] || fail "command.txt should list both invocations"

# Existing run without --resume: bad usage.
set +e
"$TD" train "${common[@]}" --out "$W/run" >/dev/null 2>&1; rc=$?
[ $rc = 2 ] || fail "rerun into an existing RUN should exit 2, got $rc"
"$TD" train "${common[@]}" --out "$W/x" --ablation no-such-thing >/dev/null 2>&1; rc=$?
[ $rc = 2 ] || fail "unknown ablation should exit 2, got $rc"
"$TD" train --config tiny --out "$W/x" >/dev/null 2>&1; rc=$?
[ $rc = 2 ] || fail "missing --data should exit 2, got $rc"
"$TD" train "${common[@]}" --out "$W/x" --resample 1.5 >/dev/null 2>&1; rc=$?
[ $rc = 2 ] || fail "--resample 1.5 should exit 2, got $rc"
set -e

# Ctrl-C: finishes the step, saves last, exits 0.
"$TD" train "${common[@]}" --out "$W/int" --epochs 200 --ablation no-ego-bev >"$W/out3.txt" 2>&1 &
PID=$!
for _ in $(seq 1 600); do [ -s "$W/int/train.jsonl" ] && break; sleep 0.1; done
# Meanwhile a second train into the same RUN is refused, naming the first (no interleaved train.jsonl).
set +e; "$TD" train "${common[@]}" --out "$W/int" --epochs 200 >/dev/null 2>"$W/lock.err"; lrc=$?; set -e
interrupt_when_training $PID "$W/int"
[ $lrc = 1 ] || fail "a second train into a running RUN should exit 1, got $lrc ($(cat "$W/lock.err"))"
grep -q "in use by another trajdiff process (pid $PID: .*train" "$W/lock.err" || fail "lock message: $(cat "$W/lock.err")"
[ $rc = 0 ] || fail "SIGINT should exit 0, got $rc"
grep -q interrupted "$W/out3.txt" || fail "no 'interrupted' message"
[ -s "$W/int/last.ckpt" ] && [ -s "$W/int/last.state" ] || fail "SIGINT did not save last.*"
grep -q '"use_ego_bev": *false' "$W/int/config.json" || fail "ablation not in config.json"

# Loss options land in the run's model config.
"$TD" train "${common[@]}" --out "$W/loss" --max-steps 1 --focal-reduction sum --w-bev 3.5 --w-diff 20 \
  --ablation no-ego-status-condition >/dev/null
grep -q '"focal_reduction": *"sum"' "$W/loss/config.json" || fail "--focal-reduction not recorded"
grep -q '"w_bev": *3.5' "$W/loss/config.json" || fail "--w-bev not recorded"
grep -q '"ego_status_condition": *false' "$W/loss/config.json" || fail "no-ego-status-condition not recorded"
set +e
"$TD" train "${common[@]}" --out "$W/x" --focal-reduction median >/dev/null 2>&1; rc=$?
[ $rc = 2 ] || fail "--focal-reduction median should exit 2, got $rc"
set -e

# --init: torchvision-named ResNet weights (tiny's widths) into the image encoder, reported in init.json;
# ResNet34 shapes into the tiny encoder: exit 1 naming the file and the tensor.
MK="$(dirname "$0")/../../engine/train/make_resnet_state_dict.py"
"$PY" "$MK" "$W/r_tiny.pt" --channels 8,16,32,64 --stem 8 --blocks 1,1,1,1
"$TD" train "${common[@]}" --out "$W/init" --max-steps 1 --init "$W/r_tiny.pt" >"$W/out_init.txt" 2>&1 \
  || { cat "$W/out_init.txt" >&2; fail "train --init failed"; }
[ -s "$W/init/init.json" ] || fail "no RUN/init.json"
"$PY" - "$W/init/init.json" <<'PYEOF' || fail "init.json does not report 72 matched, 0 missing, fc.* unexpected"
import json, sys
j = json.load(open(sys.argv[1]))
assert len(j["matched"]) == 72 == j["encoder_tensors"], j
assert j["missing"] == [] and sorted(j["unexpected"]) == ["fc.bias", "fc.weight"], j
PYEOF
grep -q "matched 72 of the image encoder's 72 tensors" "$W/out_init.txt" || fail "no --init report on stderr"
"$PY" "$MK" "$W/r34.pt" --drop layer  # ResNet34's stem (64 channels) and fc
set +e
"$TD" train "${common[@]}" --out "$W/init34" --max-steps 1 --init "$W/r34.pt" >"$W/out_init34.txt" 2>&1; rc=$?
set -e
[ $rc = 1 ] || fail "--init with ResNet34 shapes into tiny should exit 1, got $rc"
grep -q "r34.pt.*conv1.weight' has shape \[64, 3, 7, 7\]" "$W/out_init34.txt" || { cat "$W/out_init34.txt" >&2; fail "no shape message"; }

# The Ego-MLP baseline trains with the same command.
"$TD" train "${common[@]}" --out "$W/mlp" --variant ego_mlp --epochs 2 >/dev/null
grep -q '"variant": *"ego_mlp"' "$W/mlp/config.json" || fail "ego_mlp variant not recorded"

# --from: fine-tuning a trained checkpoint, a new run with its own step count and warm-up; the model is the
# checkpoint's (no --config). --train-split picks the split or scene filter trained on.
ft=(--data "$W/ds" --batch 4 --warmup 2 --log-every 1 --workers 1 --threads 1 --quiet)
"$TD" train "${ft[@]}" --out "$W/ft" --from "$W/run/last.ckpt" --max-steps 2 --lr 1e-4 --train-split train >/dev/null
[ "$(grep -c '"loss"' "$W/ft/train.jsonl")" = 2 ] || fail "--from run should log its own 2 steps"
grep -q '"step":1,' "$W/ft/train.jsonl" || fail "--from run does not start at step 1"
grep -q '"from": *".*/run/last.ckpt"' "$W/ft/config.json" || fail "--from not recorded in config.json"
grep -q '"name": *"tiny"' "$W/ft/config.json" || fail "--from did not take the checkpoint's model config"
grep -q '"from"' "$W/ft/init.json" || fail "--from not reported in RUN/init.json"
set +e
"$TD" train "${ft[@]}" --out "$W/x" --from "$W/run/last.ckpt" --config tiny >/dev/null 2>&1; rc=$?
[ $rc = 2 ] || fail "--from with --config should exit 2, got $rc"
"$TD" train "${ft[@]}" --out "$W/x" --from "$W/nosuch.ckpt" >/dev/null 2>"$W/from.err"; rc=$?
[ $rc = 1 ] && grep -q "nosuch.ckpt" "$W/from.err" || fail "a missing --from file should exit 1 naming it, got $rc"
"$TD" train "${common[@]}" --out "$W/x" --max-steps 1 --train-split train.nosuch >/dev/null 2>"$W/split.err"; rc=$?
[ $rc = 1 ] && grep -q "train.nosuch.txt" "$W/split.err" || fail "a missing --train-split filter should exit 1 naming it, got $rc"
set -e

# Validation PDMS each epoch: val_pdms lines in the log.
"$TD" train "${common[@]}" --out "$W/vp" --epochs 2 --val-pdms 3 --val-k 2 >/dev/null
[ "$(grep -c '"val_pdms"' "$W/vp/train.jsonl")" = 2 ] || fail "expected 2 val_pdms lines"
grep -q '"val_pdms".*"val_scenes":3' "$W/vp/train.jsonl" || fail "val_pdms did not score 3 scenes"
grep -q '"val_pdms_oracle"' "$W/vp/train.jsonl" || fail "--val-k 2 did not log the best-of-K PDMS"
[ ! -e "$W/vp/.val_pdms.ckpt" ] || fail "the temporary validation checkpoint was left behind"
# RUN/best_pdms.ckpt is the epoch with the highest validation PDMS (the first of equals), and says so.
best_line=$(grep '"val_pdms"' "$W/vp/train.jsonl" | awk -F'"val_pdms":' '{split($2, a, /[,}]/); print a[1], NR, $0}' |
  sort -k1,1gr -k2,2n | head -1)
best_step=$(echo "$best_line" | grep -o '"step":[0-9]*' | cut -d: -f2)
best_pdms=$(echo "$best_line" | cut -d' ' -f1)
[ -s "$W/vp/best_pdms.ckpt" ] || fail "--val-pdms did not write best_pdms.ckpt"
"$TD" info --ckpt "$W/vp/best_pdms.ckpt" --json > "$W/vp-info.json"
grep -q "\"step\": $best_step," "$W/vp-info.json" || fail "best_pdms.ckpt is not the step of the highest val_pdms ($best_step)"
grep -q '"val_pdms_scenes": 3' "$W/vp-info.json" || fail "info does not report best_pdms.ckpt's validation scenes"
"$TD" info --ckpt "$W/vp/best_pdms.ckpt" | grep -q "validation PDMS" || fail "info does not print the validation PDMS"
[ -n "$best_pdms" ] || fail "no val_pdms value parsed"
[ ! -e "$W/run/best_pdms.ckpt" ] || fail "a run without --val-pdms wrote best_pdms.ckpt"
# The best validation PDMS survives --resume: one epoch, then a resume to two; the untrained tiny model
# scores the same both epochs, so best_pdms.ckpt must stay the first epoch's (a forgotten best would let
# the second epoch overwrite it).
"$TD" train "${common[@]}" --out "$W/vpr" --epochs 1 --val-pdms 3 >/dev/null
first=$("$TD" info --ckpt "$W/vpr/best_pdms.ckpt" --json | grep -o '"step": [0-9]*')
p1=$(grep -o '"val_pdms":[0-9.e-]*' "$W/vpr/train.jsonl" | cut -d: -f2)
"$TD" train "${common[@]}" --out "$W/vpr" --epochs 2 --val-pdms 3 --resume >/dev/null
p2=$(grep -o '"val_pdms":[0-9.e-]*' "$W/vpr/train.jsonl" | tail -1 | cut -d: -f2)
after=$("$TD" info --ckpt "$W/vpr/best_pdms.ckpt" --json | grep -o '"step": [0-9]*')
if awk "BEGIN { exit !($p2 > $p1) }"; then
  [ "$after" != "$first" ] || fail "a higher validation PDMS after --resume did not replace best_pdms.ckpt"
else
  [ "$after" = "$first" ] || fail "best_pdms.ckpt was overwritten after --resume by a PDMS no higher ($p2 <= $p1)"
fi

# Two ranks (--nproc 2): Ctrl-C to the launcher stops both ranks at the same step, saves and exits 0.
"$TD" train "${common[@]}" --out "$W/ddp" --epochs 200 --nproc 2 >"$W/out4.txt" 2>&1 &
interrupt_when_training $! "$W/ddp"
[ $rc = 0 ] || { cat "$W/out4.txt" >&2; fail "SIGINT to --nproc 2 should exit 0, got $rc"; }
[ "$(grep -c '^interrupted at step' "$W/out4.txt")" = 1 ] || fail "rank 0 should report the interruption once"
[ -s "$W/ddp/last.ckpt" ] || fail "--nproc 2 SIGINT did not save last.ckpt"
"$TD" train "${common[@]}" --out "$W/ddp" --epochs 200 --max-steps 1 --resume >/dev/null 2>&1 && fail "resume of a 2-rank run in 1 process should fail"
echo "train CLI OK"
