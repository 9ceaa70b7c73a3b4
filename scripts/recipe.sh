# The demo training recipe (issue 17), sourced by scripts/train-demo.sh and scripts/paper-tables.sh so that
# the demo checkpoint and every row of the paper tables are trained by the same commands:
#   data      a stage-1 world (every scene), a stage-2 world (its curated scenes) and a held-out test world
#             with a fresh seed, curated as NAVSIM's navtest is (docs/metrics.md "Curated splits");
#   stage 1   from random weights on every scene of the stage-1 world;
#   stage 2   `train --from` stage 1 on the curated scenes of the stage-2 world.
# Every function is resumable: finished datasets are kept and `train --resume` continues a run.
# Knobs (environment, read when this file is sourced): TD (the trajdiff binary), LOGS (800) / SEED (17)
# the stage-1 world, TEST_LOGS (160) / TEST_SEED (1017) the test world, FT_LOGS (960) / FT_SEED (18) the
# stage-2 world; EPOCHS (6), BATCH (32), LR (6e-4), WARMUP (300), NPROC (2), VAL_PDMS (96), CKPT_EVERY
# (500); FT_EPOCHS (33), FT_LR (3e-4), FT_WARMUP (100); SMOKE=1 shrinks everything to a few minutes.
LOGS="${LOGS:-800}" SEED="${SEED:-17}" TEST_SEED="${TEST_SEED:-1017}" TEST_LOGS="${TEST_LOGS:-160}"
EPOCHS="${EPOCHS:-6}" BATCH="${BATCH:-32}" LR="${LR:-6e-4}" WARMUP="${WARMUP:-300}" NPROC="${NPROC:-2}"
VAL_PDMS="${VAL_PDMS:-96}" CKPT_EVERY="${CKPT_EVERY:-500}"
FT_LOGS="${FT_LOGS:-960}" FT_SEED="${FT_SEED:-18}" FT_EPOCHS="${FT_EPOCHS:-33}" FT_LR="${FT_LR:-3e-4}" FT_WARMUP="${FT_WARMUP:-100}"
if [ "${SMOKE:-0}" = 1 ]; then
  LOGS=6 TEST_LOGS=4 EPOCHS=2 WARMUP=5 VAL_PDMS=8 CKPT_EVERY=0 FT_LOGS=8 FT_EPOCHS=2 FT_WARMUP=2
fi

# recipe_data DATA TEST_DIR FT_DATA: the three worlds and their curated filters. `gen` keeps finished
# logs, so an interrupted generation continues; a filter that exists is not computed again.
recipe_data() {
  local data=$1 test=$2 ft=$3
  "$TD" gen --out "$data" --logs "$LOGS" --seed "$SEED" --config small --quiet
  "$TD" gen --out "$test" --logs "$TEST_LOGS" --seed "$TEST_SEED" --config small --split-ratios 0,0,1 --quiet
  [ -f "$test/splits/test.curated.txt" ] || "$TD" curate --data "$test" --split test --quiet
  # Stage 2's world: another seed, 90 % training logs; its training and validation splits curated.
  "$TD" gen --out "$ft" --logs "$FT_LOGS" --seed "$FT_SEED" --config small --split-ratios 0.9,0.1,0 --quiet
  local s
  for s in train val; do
    [ -f "$ft/splits/$s.curated.txt" ] || "$TD" curate --data "$ft" --split "$s" --quiet
  done
}

# recipe_train ARGS: `$TD train ARGS`, its summary on stdout. `train` exits 0 when Ctrl-C or SIGTERM stops
# it (it saves last first), so a script that went on would evaluate and ship a half-trained run; this
# returns 3 then instead ("interrupted at step" in the summary), and the script stops until run again.
recipe_train() {
  local out rc=0
  out=$("$TD" train "$@") || rc=$?
  [ -z "$out" ] || printf '%s\n' "$out"
  [ "$rc" = 0 ] || return "$rc"
  if printf '%s\n' "$out" | grep -q '^interrupted at step'; then
    echo "recipe: training stopped before its last step (Ctrl-C or SIGTERM); run the script again to resume it" >&2
    return 3
  fi
}

# recipe_stage1 DATA RUN [train flags, e.g. --ablation no-trajbev]: 2 ranks (c10d Gloo, one thread each:
# the fastest launch on 2 cores, docs/results.md), global batch 32, AdamW at the paper's 6e-4 with warm-up
# and cosine decay over all epochs, the presets' loss (docs/model.md "Losses"), validation loss every
# epoch on 16 batches and the single-sample PDMS of VAL_PDMS validation scenes.
recipe_stage1() {
  local data=$1 run=$2; shift 2
  recipe_train --config small --data "$data" --out "$run" --nproc "$NPROC" --epochs "$EPOCHS" \
    --batch "$BATCH" --lr "$LR" --warmup "$WARMUP" --workers 1 --val-batches 16 --val-pdms "$VAL_PDMS" \
    --ckpt-every "$CKPT_EVERY" --log-every 20 --seed 0 --resume "$@"
}

# recipe_stage2 FROM_CKPT FT_DATA RUN [train flags]: a new run from stage 1's weights (fresh AdamW
# moments, its own warm-up and cosine decay) on train.curated, validating on val.curated. The model
# (config, variant, ablations) is the checkpoint's.
recipe_stage2() {
  local from=$1 ft=$2 run=$3; shift 3
  recipe_train --from "$from" --data "$ft" --train-split train.curated --val-split val.curated \
    --out "$run" --nproc "$NPROC" --epochs "$FT_EPOCHS" --batch "$BATCH" --lr "$FT_LR" --warmup "$FT_WARMUP" \
    --workers 1 --val-batches 16 --val-pdms "$VAL_PDMS" --ckpt-every "$CKPT_EVERY" --log-every 20 --seed 0 \
    --resume "$@"
}

# recipe_curve RUN: RUN/val_curve.csv, one line per epoch (losses and validation PDMS) from
# RUN/train.jsonl, and a text plot of it on stdout.
recipe_curve() {
  "${PYTHON:-python3}" - "$1/train.jsonl" "$1/val_curve.csv" <<'PYEOF'
import json, os, sys
src, dst = sys.argv[1], sys.argv[2]
epochs = {}
for line in open(src):
    line = line.strip()
    if not line:
        continue
    j = json.loads(line)
    if "val_loss" in j or "val_pdms" in j:
        epochs.setdefault(int(round(j["epoch"])), {}).update(j)
cols = ["epoch", "step", "time", "val_loss", "val_loss_bev", "val_loss_diffusion", "val_focal_per_positive",
        "val_pdms", "val_nc", "val_dac", "val_ep"]
with open(dst + ".tmp", "w") as f:
    f.write(",".join(cols) + "\n")
    for e in sorted(epochs):
        f.write(",".join(str(epochs[e].get(c, "")) for c in cols) + "\n")
os.replace(dst + ".tmp", dst)
print(f"validation curve: {dst}")
for e in sorted(epochs):
    j = epochs[e]
    pd = j.get("val_pdms")
    bar = "#" * int(round(40 * pd)) if pd is not None else ""
    print(f"  epoch {e:3d}  step {j.get('step', 0):6d}  L_diff {j.get('val_loss_diffusion', float('nan')):.4f}"
          f"  focal/pos {j.get('val_focal_per_positive', float('nan')):.3f}  PDMS {pd if pd is not None else float('nan'):.3f} {bar}")
PYEOF
}
