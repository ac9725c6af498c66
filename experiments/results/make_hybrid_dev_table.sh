#!/usr/bin/env bash
# The dev-split runs behind tddm-hybrid's defaults (docs/simulation.md): each setting simulated on the
# dev split (NR) with a model folder, then one table. Every run is deterministic.
#   experiments/results/make_hybrid_dev_table.sh [JOBS] [MODEL_DIR] [OUT_DIR] > table.md
# docs/simulation.md's full table: MODEL_DIR runs/world-turns/model (T, the model shipped until S:
# bit-identical to models/tddm-world at commit 410d976), OUT_DIR runs/hybrid/dev-T. SET=short runs
# and prints only the settings re-checked on the shipped model S (MODEL_DIR models/tddm-world).
set -euo pipefail
cd "$(dirname "$0")/../.."
JOBS=${1:-2}
MODEL=${2:-models/tddm-world}
OUT=${3:-runs/hybrid/dev-$(basename "$MODEL")}
SET=${SET:-full}
DEV=runs/baselines/splits/dev/scenarios.h5
PLAIN=$OUT/tddm-plain-nr
[ -f "$DEV" ] || build/tddm split --name dev --out runs/baselines/splits/dev --jobs "$JOBS" >&2
run() {
  local name=$1; shift
  [ -f "$OUT/$name-nr/summary.json" ] || build/tddm simulate --planner tddm-hybrid --model "$MODEL" --scenarios "$DEV" \
    --mode nr --out "$OUT/$name-nr" --jobs "$JOBS" --renders 0 "$@" > /dev/null
}
for p in idm pdm-closed; do
  [ -f "runs/baselines/dev/$p-nr/summary.json" ] ||
    build/tddm simulate --planner "$p" --scenarios "$DEV" --mode nr --out "runs/baselines/dev/$p-nr" --jobs "$JOBS" > /dev/null
done
[ -f "$PLAIN/summary.json" ] ||
  build/tddm simulate --planner tddm --model "$MODEL" --scenarios "$DEV" --mode nr --out "$PLAIN" --jobs "$JOBS" --renders 0 > /dev/null
ALL='anchors=0'
ONE='lateral_offsets=[0.0]'
WIDE='lateral_offsets=[0.0,-1.0,1.0]'
if [ "$SET" = short ]; then
  run k5-wide anchors=5 "$WIDE"
  run k3-wide anchors=3 "$WIDE"
  run k10-wide anchors=10 "$WIDE"
  run k5-wide-w6 anchors=5 "$WIDE" model_score_weight=6
  run k5-wide-cons2 anchors=5 "$WIDE" pdm.consistency_weight=2
  run k5-wide-comfort5 anchors=5 "$WIDE" pdm.comfort_weight=5
  run k5-wide-centre anchors=5 "$WIDE" centreline=true
  python3 experiments/results/hybrid_dev_table.py \
    "$PLAIN=tddm (plain: pruned to one plan)" \
    "$OUT/k5-wide-nr=**defaults**: \`anchors=5\`, offsets -1, 0, 1 m (15 plans)" \
    "$OUT/k3-wide-nr=\`anchors=3\`, offsets -1, 0, 1 m (9 plans)" \
    "$OUT/k10-wide-nr=\`anchors=10\`, offsets -1, 0, 1 m (30 plans)" \
    "$OUT/k5-wide-w6-nr=defaults with \`model_score_weight=6\`" \
    "$OUT/k5-wide-cons2-nr=defaults with \`pdm.consistency_weight=2\`" \
    "$OUT/k5-wide-comfort5-nr=defaults with \`pdm.comfort_weight=5\`" \
    "$OUT/k5-wide-centre-nr=defaults + \`centreline=true\` (30 plans)" \
    "runs/baselines/dev/pdm-closed-nr=pdm-closed" \
    "runs/baselines/dev/idm-nr=idm"
  exit 0
fi
run model $ALL $ONE
run w2 $ALL $ONE model_score_weight=2
run w6 $ALL $ONE model_score_weight=6
run acc2 $ALL $ONE accel_max=1.5 decel_max=4.0
run acc3 $ALL $ONE accel_max=1.5 decel_max=1000
run wide $ALL "$WIDE"
run k10-wide anchors=10 "$WIDE"
run k5-wide anchors=5 "$WIDE"
run k5-wide-w2 anchors=5 "$WIDE" model_score_weight=2
run k5-wide-w6 anchors=5 "$WIDE" model_score_weight=6
run k5-wide-hist20 anchors=5 "$WIDE" pdm.comfort_history=20
run k3-wide anchors=3 "$WIDE"
run k5 anchors=5 $ONE
run k5-wide5 anchors=5 'lateral_offsets=[0.0,-0.5,0.5,-1.0,1.0]'
run k5-wide-speed anchors=5 "$WIDE" 'speed_factors=[0.5,1.0]'
run centre $ALL $ONE centreline=true
run centre-w2 $ALL $ONE centreline=true model_score_weight=2
run k5-wide-centre anchors=5 "$WIDE" centreline=true
run k5-wide-cons2 anchors=5 "$WIDE" pdm.consistency_weight=2
run k5-wide-cons4 anchors=5 "$WIDE" pdm.consistency_weight=4
run k5-wide-comfort5 anchors=5 "$WIDE" pdm.comfort_weight=5
run k5-wide-comfort10 anchors=5 "$WIDE" pdm.comfort_weight=10
python3 experiments/results/hybrid_dev_table.py \
  "$PLAIN=tddm (plain: pruned to one plan)" \
  "$OUT/model-nr=\`anchors=0 lateral_offsets=[0]\`: all 20 model plans" \
  "$OUT/w2-nr=... with \`model_score_weight=2\`" \
  "$OUT/w6-nr=... with \`model_score_weight=6\`" \
  "$OUT/acc2-nr=... with \`accel_max=1.5 decel_max=4\`" \
  "$OUT/acc3-nr=... with \`accel_max=1.5 decel_max=1000\`" \
  "$OUT/wide-nr=\`anchors=0\`, offsets -1, 0, 1 m (60 plans)" \
  "$OUT/k10-wide-nr=\`anchors=10\`, offsets -1, 0, 1 m (30 plans)" \
  "$OUT/k5-wide-nr=**defaults**: \`anchors=5\`, offsets -1, 0, 1 m (15 plans)" \
  "$OUT/k5-wide-w2-nr=defaults with \`model_score_weight=2\`" \
  "$OUT/k5-wide-w6-nr=defaults with \`model_score_weight=6\`" \
  "$OUT/k5-wide-hist20-nr=defaults with \`pdm.comfort_history=20\`" \
  "$OUT/k5-wide-cons2-nr=defaults with \`pdm.consistency_weight=2\`" \
  "$OUT/k5-wide-cons4-nr=defaults with \`pdm.consistency_weight=4\`" \
  "$OUT/k5-wide-comfort5-nr=defaults with \`pdm.comfort_weight=5\`" \
  "$OUT/k5-wide-comfort10-nr=defaults with \`pdm.comfort_weight=10\`" \
  "$OUT/k3-wide-nr=\`anchors=3\`, offsets -1, 0, 1 m (9 plans)" \
  "$OUT/k5-nr=\`anchors=5\`, no offsets (5 plans)" \
  "$OUT/k5-wide5-nr=\`anchors=5\`, offsets -1, -0.5, 0, 0.5, 1 m (25 plans)" \
  "$OUT/k5-wide-speed-nr=defaults with \`speed_factors=[0.5,1.0]\` (30 plans)" \
  "$OUT/centre-nr=all 20 model plans + \`centreline=true\` (35 plans)" \
  "$OUT/centre-w2-nr=... with \`model_score_weight=2\`" \
  "$OUT/k5-wide-centre-nr=defaults + \`centreline=true\` (30 plans)" \
  "runs/baselines/dev/pdm-closed-nr=pdm-closed" \
  "runs/baselines/dev/idm-nr=idm"
