#!/usr/bin/env bash
# Reproduces the paper-style tables of docs/results.md on our generated benchmark: generates the dataset,
# trains TrajDiff, its ablations and the Ego-MLP with the same trainer and budget, evaluates everything on
# the test split by the paper's protocol (one sample per scene) and prints the Markdown tables
# (scripts/paper_tables.py).
#   bash scripts/paper-tables.sh [BUILD_DIR] [OUT_DIR]      (defaults: build, runs/bench)
# Steps already done (a run with last.ckpt at its final step, an eval JSON) are skipped, so the script
# can be stopped and started again. On the 2-core machine the trainings take about 20-30 minutes each.
set -euo pipefail
BIN="${1:-build}/app/trajdiff"
OUT="${2:-runs/bench}"
DATA=out/bench-small
mkdir -p "$OUT/eval"
[ -f "$DATA/dataset.json" ] || "$BIN" gen --out "$DATA" --logs 120 --seed 1 --config small

TRAIN=(--config small --data "$DATA" --epochs 6 --batch 32 --lr 6e-4 --warmup 50 --workers 1 --threads 1
       --val-batches 4 --val-pdms 48 --seed 0 --quiet)
train() {  # name, extra flags...
  local name=$1; shift
  if [ -f "$OUT/$name/last.ckpt" ] && grep -q '"step":504' "$OUT/$name/train.jsonl" 2>/dev/null; then return; fi
  local resume=(); [ -f "$OUT/$name/last.ckpt" ] && resume=(--resume)
  "$BIN" train "${TRAIN[@]}" --out "$OUT/$name" "${resume[@]}" "$@" > "$OUT/$name.log" 2>&1
}
train trajdiff
train no-trajbev --ablation no-trajbev
train ego-mlp --variant ego_mlp
train no-bev-cross-attn --ablation no-bev-cross-attn
train no-ego-bev --ablation no-ego-bev
train const-radius --ablation const-radius --const-sigma 2.0
train const-radius-8m --ablation const-radius --const-sigma 8.0

ev() {  # json name, eval flags...
  local name=$1; shift
  [ -f "$OUT/eval/$name.json" ] || "$BIN" eval --data "$DATA" --split test --quiet --csv "$OUT/eval/$name.csv" \
    --json "$OUT/eval/$name.json" "$@" > /dev/null
}
ev expert --planner expert
ev constant-velocity --planner constant-velocity
ev pdm-closed --planner pdm-closed
# The paper's protocol: one sample per scene (eval's default --select single, K = 1), seeded per scene.
for r in trajdiff no-trajbev ego-mlp no-bev-cross-attn no-ego-bev const-radius const-radius-8m; do
  [ -f "$OUT/$r/last.ckpt" ] && ev "$r" --ckpt "$OUT/$r/last.ckpt"
done
# Table 5: best-of-K (K = 1 is the single-sample row above); the medoid of 10 as a labelled departure.
for k in 3 5 10; do ev "oracle-k$k" --ckpt "$OUT/trajdiff/last.ckpt" --k "$k" --select oracle; done
ev medoid-k10 --ckpt "$OUT/trajdiff/last.ckpt" --k 10 --select medoid
for s in 3 5 10 20 40; do ev "steps-$s" --ckpt "$OUT/trajdiff/last.ckpt" --steps "$s"; done
python3 "$(dirname "$0")/paper_tables.py" "$OUT"
