#!/usr/bin/env bash
# The demo recipe: trains the `small` TrajDiff on a 2-core machine in two stages, writes their validation
# curves and scores the result on a test split generated with a seed it never trained on, by the paper's
# protocol (one sample per scene):
#   stage 1  from random weights on every scene of an 800-log world (6 epochs, 3360 steps);
#   stage 2  `train --from` stage 1 on the curated (hard) scenes of a second, 960-log world (11 epochs,
#            2112 steps, half the learning rate): NAVSIM's navtrain is such a scene filter too.
# Steps take 0.75 s (AMD EPYC) to 2.1 s (Intel Xeon, loaded) on 2 cores: 1.5 to 3.5 hours in all.
#
#   bash scripts/train-demo.sh [OUT]          (default OUT = runs/demo; BUILD=build, TD=$BUILD/app/trajdiff)
#
# Every step is resumable: run the same command again after Ctrl-C, SIGTERM, a reboot or the end of a
# session and it continues where it stopped (finished datasets are kept, `train --resume` continues the
# run bit-exactly from its last saved step, finished evaluations are skipped). Knobs (environment):
#   LOGS (800) training-set logs, SEED (17) its generation seed, TEST_SEED (1017) the held-out test set's,
#   TEST_LOGS (160: its curated split has > 1000 scenes), TEST_DIR (OUT/test-data), EPOCHS (6), EGO_EPOCHS (12: the Ego-MLP's), BATCH (32), LR (6e-4), WARMUP (300), NPROC (2), VAL_PDMS (96) scenes
#   scored each epoch, CKPT_EVERY (500) steps; stage 2: FT_LOGS (960) and FT_SEED (18) its world,
#   FT_EPOCHS (11), FT_LR (3e-4), FT_WARMUP (100); SMOKE=1 (a few minutes: 6 logs, 2 epochs, to check the
#   recipe end to end).
# Outputs in OUT: data/ (train/val/test splits), test-data/ (fresh seed; its scene filter test.curated,
# the scenes constant velocity fails and the expert solves, docs/metrics.md "Curated splits"), run/ (train.jsonl, last.ckpt,
# best.ckpt, step_N.ckpt, command.txt), run/val_curve.csv (one line per epoch), ft-data/ (stage 2's world and
# its train.curated / val.curated filters), run-ft/ (stage 2: the demo checkpoint is run-ft/last.ckpt, and
# run-ft/val_curve.csv), eval/*.json|csv.
set -euo pipefail
OUT="${1:-runs/demo}"
BUILD="${BUILD:-build}"
TD="${TD:-$BUILD/app/trajdiff}"
HERE="$(cd "$(dirname "$0")" && pwd)"
PY="${PYTHON:-python3}"
LOGS="${LOGS:-800}" SEED="${SEED:-17}" TEST_SEED="${TEST_SEED:-1017}" TEST_LOGS="${TEST_LOGS:-160}"
TEST_DIR="${TEST_DIR:-$OUT/test-data}"
EPOCHS="${EPOCHS:-6}" EGO_EPOCHS="${EGO_EPOCHS:-12}" BATCH="${BATCH:-32}" LR="${LR:-6e-4}" WARMUP="${WARMUP:-300}" NPROC="${NPROC:-2}"
VAL_PDMS="${VAL_PDMS:-96}" CKPT_EVERY="${CKPT_EVERY:-500}"
FT_LOGS="${FT_LOGS:-960}" FT_SEED="${FT_SEED:-18}" FT_EPOCHS="${FT_EPOCHS:-11}" FT_LR="${FT_LR:-3e-4}" FT_WARMUP="${FT_WARMUP:-100}"
if [ "${SMOKE:-0}" = 1 ]; then
  LOGS=6 TEST_LOGS=4 EPOCHS=2 EGO_EPOCHS=2 WARMUP=5 VAL_PDMS=8 CKPT_EVERY=0 FT_LOGS=8 FT_EPOCHS=2 FT_WARMUP=2
fi
[ -x "$TD" ] || { echo "train-demo: no trajdiff binary at $TD (build first, or set TD=...)" >&2; exit 2; }
mkdir -p "$OUT/eval"

# 1. Data: the training world (train / val / test splits by log) and a held-out test world with a fresh
#    seed, and its curated split. `gen` keeps finished logs, so an interrupted generation continues.
"$TD" gen --out "$OUT/data" --logs "$LOGS" --seed "$SEED" --config small --quiet
"$TD" gen --out "$TEST_DIR" --logs "$TEST_LOGS" --seed "$TEST_SEED" --config small --split-ratios 0,0,1 --quiet
[ -f "$TEST_DIR/splits/test.curated.txt" ] || "$TD" curate --data "$TEST_DIR" --split test --quiet

# 2. Training: 2 ranks (c10d Gloo, one thread each: the fastest launch on 2 cores, docs/results.md),
#    global batch 32, AdamW at the paper's 6e-4 with warm-up and cosine decay over all epochs, the
#    presets' loss (docs/model.md "Losses"), validation loss every epoch on 16 batches and the
#    single-sample PDMS of VAL_PDMS validation scenes. --resume starts a new run when there is none.
"$TD" train --config small --data "$OUT/data" --out "$OUT/run" --nproc "$NPROC" --epochs "$EPOCHS" \
  --batch "$BATCH" --lr "$LR" --warmup "$WARMUP" --workers 1 --val-batches 16 --val-pdms "$VAL_PDMS" \
  --ckpt-every "$CKPT_EVERY" --log-every 20 --seed 0 --resume

# The Ego-MLP baseline (ego status only) on the same data: the shortcut TrajDiff has to beat.
"$TD" train --config small --variant ego_mlp --data "$OUT/data" --out "$OUT/ego-mlp" --epochs "$EGO_EPOCHS" \
  --batch "$BATCH" --lr 1e-3 --warmup 50 --workers 1 --val-batches 16 --seed 0 --quiet --resume > /dev/null

# 2b. Stage 2: a second world (another seed, 90 % training logs), its training and validation splits
#     curated as the test split is (docs/metrics.md "Curated splits"), and `train --from` stage 1's last
#     checkpoint on train.curated, validating on val.curated. A new run: fresh AdamW moments, its own
#     warm-up and cosine decay.
"$TD" gen --out "$OUT/ft-data" --logs "$FT_LOGS" --seed "$FT_SEED" --config small --split-ratios 0.9,0.1,0 --quiet
for S in train val; do
  [ -f "$OUT/ft-data/splits/$S.curated.txt" ] || "$TD" curate --data "$OUT/ft-data" --split "$S" --quiet
done
"$TD" train --from "$OUT/run/last.ckpt" --data "$OUT/ft-data" --train-split train.curated --val-split val.curated \
  --out "$OUT/run-ft" --nproc "$NPROC" --epochs "$FT_EPOCHS" --batch "$BATCH" --lr "$FT_LR" --warmup "$FT_WARMUP" \
  --workers 1 --val-batches 16 --val-pdms "$VAL_PDMS" --ckpt-every "$CKPT_EVERY" --log-every 20 --seed 0 --resume

# 3. The validation curves of both stages: one CSV line per epoch (losses and validation PDMS), and a text plot.
for RUN in run run-ft; do
"$PY" - "$OUT/$RUN/train.jsonl" "$OUT/$RUN/val_curve.csv" <<'PYEOF'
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
done

# 4. Held-out evaluation, one sample per scene, on the curated split (the headline) and on the whole
#    test split; best-of-10 and the samples' spread as Table 5 does; the baselines on the same scenes;
#    the stationary-ego subset (scripts/eval_subsets.py).
for SPLIT in test.curated test; do
  mkdir -p "$OUT/eval/$SPLIT"
  ev() {  # name, eval flags...
    local name=$1; shift
    [ -f "$OUT/eval/$SPLIT/$name.json" ] || "$TD" eval --data "$TEST_DIR" --split "$SPLIT" --quiet \
      --csv "$OUT/eval/$SPLIT/$name.csv" --json "$OUT/eval/$SPLIT/$name.json" "$@" > "$OUT/eval/$SPLIT/$name.txt"
    grep -E "^(select|all )" "$OUT/eval/$SPLIT/$name.txt" | sed "s/^/  $SPLIT $name: /"
  }
  ev trajdiff --ckpt "$OUT/run-ft/last.ckpt"
  ev trajdiff-k10 --ckpt "$OUT/run-ft/last.ckpt" --k 10 --select oracle
  ev trajdiff-stage1 --ckpt "$OUT/run/last.ckpt"
  ev ego-mlp --ckpt "$OUT/ego-mlp/last.ckpt"
  ev expert --planner expert
  ev constant-velocity --planner constant-velocity
  ev pdm-closed --planner pdm-closed
  "$PY" "$HERE/eval_subsets.py" --data "$TEST_DIR" --json "$OUT/eval/$SPLIT/subsets.json" \
    "$OUT/eval/$SPLIT/trajdiff.csv" "$OUT/eval/$SPLIT/ego-mlp.csv" "$OUT/eval/$SPLIT/constant-velocity.csv" \
    "$OUT/eval/$SPLIT/pdm-closed.csv"
done
