#!/usr/bin/env bash
# Re-runs the paper's Tables 1, 2, 4, 5 and 6 on world v2 through the demo recipe (scripts/recipe.sh):
# every trained row is a stage-1 training with the row's flags followed by stage 2 from it, exactly as
# the demo checkpoint was trained, and every row is scored on the held-out test.curated split by the
# paper's protocol (one sample per scene). Prints the Markdown tables (scripts/paper_tables.py).
#
#   bash scripts/paper-tables.sh [OUT]     (default OUT = runs/tables; BUILD=build, TD=$BUILD/app/trajdiff)
#
# The "TrajDiff (all)" row, the Ego-MLP, the three worlds and the baselines are scripts/train-demo.sh's
# (DEMO=runs/demo; it is run first and skips what it has done). ROWS picks the ablation rows to train
# (default all): no-trajbev no-ego-bev no-bev-cross-attn none const-radius-2m const-radius-8m. Each row
# costs one stage-1 and one stage-2 training (33 epochs since session 15): about 2 hours on 2 AMD EPYC
# cores (docs/results.md). Everything is resumable: run it again and it continues.
set -euo pipefail
OUT="${1:-runs/tables}"
BUILD="${BUILD:-build}"
TD="${TD:-$BUILD/app/trajdiff}"
HERE="$(cd "$(dirname "$0")" && pwd)"
DEMO="${DEMO:-runs/demo}"
TEST_DIR="${TEST_DIR:-$DEMO/test-data}"
ROWS="${ROWS:-no-trajbev no-ego-bev no-bev-cross-attn none const-radius-2m const-radius-8m}"
source "$HERE/recipe.sh"
[ -x "$TD" ] || { echo "paper-tables: no trajdiff binary at $TD (build first, or set TD=...)" >&2; exit 2; }

TD="$TD" TEST_DIR="$TEST_DIR" bash "$HERE/train-demo.sh" "$DEMO"
mkdir -p "$OUT/eval"

row_flags() {  # the training flags of a row (Table 2: TB-DiT design; Table 4: the heatmap target's radius)
  case "$1" in
    no-trajbev) echo --ablation no-trajbev ;;
    no-ego-bev) echo --ablation no-ego-bev ;;
    no-bev-cross-attn) echo --ablation no-bev-cross-attn ;;
    none) echo --ablation no-trajbev --ablation no-ego-bev --ablation no-bev-cross-attn ;;
    const-radius-2m) echo --ablation const-radius --const-sigma 2.0 ;;
    const-radius-8m) echo --ablation const-radius --const-sigma 8.0 ;;
    *) echo "paper-tables: unknown row '$1'" >&2; return 2 ;;
  esac
}

ev() {  # name, eval flags...: one JSON per evaluation, skipped when it exists
  local name=$1; shift
  [ -f "$OUT/eval/$name.json" ] || "$TD" eval --data "$TEST_DIR" --split test.curated --quiet \
    --csv "$OUT/eval/$name.csv" --json "$OUT/eval/$name.json" "$@" > "$OUT/eval/$name.txt"
}

for row in $ROWS; do
  flags=$(row_flags "$row")
  # shellcheck disable=SC2086  # the flags are words
  recipe_stage1 "$DEMO/data" "$OUT/$row/run" --quiet $flags
  recipe_stage2 "$OUT/$row/run/last.ckpt" "$DEMO/ft-data" "$OUT/$row/run-ft" --quiet
  recipe_curve "$OUT/$row/run-ft" > /dev/null
  # K = 10 samples: sample 0 is the single-sample row; best of 10 and the spread beside it.
  ev "$row" --ckpt "$OUT/$row/run-ft/last.ckpt" --k 10 --select oracle --samples-csv "$OUT/eval/$row-samples.csv"
  ev "$row-stage1" --ckpt "$OUT/$row/run/last.ckpt"
done

C="$DEMO/run-ft/last.ckpt"
ev trajdiff --ckpt "$C"
ev trajdiff-stage1 --ckpt "$DEMO/run/last.ckpt"
ev ego-mlp --ckpt "$DEMO/ego-mlp/last.ckpt"
ev expert --planner expert
ev constant-velocity --planner constant-velocity
ev pdm-closed --planner pdm-closed
# Table 5: best of K (K = 1 is the single-sample row); the medoid of 10 as a labelled departure.
for k in 3 5 10; do ev "oracle-k$k" --ckpt "$C" --k "$k" --select oracle; done
ev medoid-k10 --ckpt "$C" --k 10 --select medoid
# Table 6: DDIM steps, one sample (20 is the single-sample row).
for s in 3 12 40; do ev "steps-$s" --ckpt "$C" --steps "$s"; done
"${PYTHON:-python3}" "$HERE/paper_tables.py" "$OUT"
