#!/usr/bin/env bash
# The demo recipe: trains the `small` TrajDiff on a 2-core machine in two stages, writes their validation
# curves and scores the result on a test split generated with a seed it never trained on, by the paper's
# protocol (one sample per scene):
#   stage 1  from random weights on every scene of an 800-log world (6 epochs, 3360 steps);
#   stage 2  `train --from` stage 1 on the curated (hard) scenes of a second, 960-log world (33 epochs,
#            6336 steps, half the learning rate): NAVSIM's navtrain is such a scene filter too.
# 9696 steps of 0.72-0.75 s on 2 AMD EPYC cores: about 2.1 hours in all (an Intel Xeon that took 2.1 s a
# step under load would need about 5.5 hours).
#
#   bash scripts/train-demo.sh [OUT]          (default OUT = runs/demo; BUILD=build, TD=$BUILD/app/trajdiff)
#
# Every step is resumable: run the same command again after Ctrl-C, SIGTERM, a reboot or the end of a
# session and it continues where it stopped (finished datasets are kept, `train --resume` continues the
# run bit-exactly from its last saved step, finished evaluations are skipped). Knobs (environment):
#   LOGS (800) training-set logs, SEED (17) its generation seed, TEST_SEED (1017) the held-out test set's,
#   TEST_LOGS (160: its curated split has > 1000 scenes), TEST_DIR (OUT/test-data), EPOCHS (6), EGO_EPOCHS (12: the Ego-MLP's), BATCH (32), LR (6e-4), WARMUP (300), NPROC (2), VAL_PDMS (96) scenes
#   scored each epoch, CKPT_EVERY (500) steps; stage 2: FT_LOGS (960) and FT_SEED (18) its world,
#   FT_EPOCHS (33), FT_LR (3e-4), FT_WARMUP (100); SMOKE=1 (a few minutes: 6 logs, 2 epochs, to check the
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
TEST_DIR="${TEST_DIR:-$OUT/test-data}"
EGO_EPOCHS="${EGO_EPOCHS:-12}"
if [ "${SMOKE:-0}" = 1 ]; then EGO_EPOCHS=2; fi
# The recipe's commands and knobs (shared with scripts/paper-tables.sh).
source "$HERE/recipe.sh"
[ -x "$TD" ] || { echo "train-demo: no trajdiff binary at $TD (build first, or set TD=...)" >&2; exit 2; }
mkdir -p "$OUT/eval"

# 1. Data: the training world (train / val / test splits by log), a held-out test world with a fresh
#    seed and its curated split, and stage 2's world with its curated train and val filters.
recipe_data "$OUT/data" "$TEST_DIR" "$OUT/ft-data"

# 2. Stage 1 from random weights on every scene of the training world.
recipe_stage1 "$OUT/data" "$OUT/run"

# The Ego-MLP baseline (ego status only) on the same data: the shortcut TrajDiff has to beat.
recipe_train --config small --variant ego_mlp --data "$OUT/data" --out "$OUT/ego-mlp" --epochs "$EGO_EPOCHS" \
  --batch "$BATCH" --lr 1e-3 --warmup 50 --workers 1 --val-batches 16 --seed 0 --quiet --resume > /dev/null

# 2b. Stage 2: `train --from` stage 1's last checkpoint on the stage-2 world's train.curated, validating
#     on val.curated; the demo checkpoint is its last.ckpt.
recipe_stage2 "$OUT/run/last.ckpt" "$OUT/ft-data" "$OUT/run-ft"

# 3. The validation curves of both stages: one CSV line per epoch (losses and validation PDMS), and a text plot.
recipe_curve "$OUT/run"
recipe_curve "$OUT/run-ft"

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
