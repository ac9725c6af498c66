#!/usr/bin/env bash
# The end-to-end demo, from a fresh machine: set-up and build, a small synthetic world, statistics and
# anchors, training the small model within a wall-clock limit, export, open-loop evaluation, and
# closed-loop evaluation of TDDM next to log replay, constant velocity, IDM and PDM-Closed (NR and R) on
# a 70-scenario split; the score table is printed, plots and renders land in out/demo/index.html.
# Sized for about 30 minutes on 2 cores, build included. Usage: tools/demo.sh [--quick]
set -euo pipefail
cd "$(dirname "$0")/.."
START=$(date +%s)
QUICK=0
[ "${1:-}" = "--quick" ] && QUICK=1   # a 3-minute smoke version (tiny training)

tools/setup.sh
T=build/tddm
D=out/demo
mkdir -p "$D"
stamp() { echo "[demo $(( $(date +%s) - START ))s] $*"; }

TRAIN_SCENARIOS=700; VAL_SCENARIOS=70; EXTRA=()
if [ "$QUICK" = 1 ]; then TRAIN_SCENARIOS=56; VAL_SCENARIOS=28; EXTRA=(steps=60 time_limit_s=120 log.val_every=60 log.checkpoint_every=60); fi

stamp "generating the world: $TRAIN_SCENARIOS training scenarios, $VAL_SCENARIOS validation scenarios"
[ -f "$D/world_train/scenes.h5" ] || $T generate --out "$D/world_train" --scenarios "$TRAIN_SCENARIOS" --seed 1000 --jobs 2
[ -f "$D/world_val/scenes.h5" ] || $T generate --out "$D/world_val" --scenarios "$VAL_SCENARIOS" --seed 2000 --jobs 2
[ -f "$D/split/scenarios.h5" ] || $T split --name demo5 --specs configs/demo/splits --out "$D/split" --jobs 2

stamp "statistics and anchors"
$T stats --data "$D/world_train/scenes.h5" --out "$D/stats.json"
$T anchors --data "$D/world_train/scenes.h5" --stats "$D/stats.json" --k 20 --seed 0 --out "$D/anchors.h5"

stamp "training (wall-clock limit in configs/demo/train.json)"
$T train --config configs/demo/train.json --out "$D/run" data.stats="$D/stats.json" data.anchors="$D/anchors.h5" \
  data.train="[\"$D/world_train/scenes.h5\"]" data.val="[\"$D/world_val/scenes.h5\"]" "${EXTRA[@]}"
$T export --run "$D/run" --out "$D/model"

stamp "open-loop evaluation"
$T evaluate --model "$D/model" --scenes "$D/world_val/scenes.h5" --out "$D/open_loop" --jobs 2 > "$D/open_loop.txt"
for k in 0 1 2 3; do
  i=$(( 5 + k * VAL_SCENARIOS * 30 / 4 ))  # 30 samples per generated scenario
  $T plan --model "$D/model" --scenes "$D/world_val/scenes.h5" --index "$i" --svg "$D/plan_$i.svg" > /dev/null || true
done

stamp "closed-loop evaluation on $D/split (70 scenarios), NR and R"
for planner in tddm log-replay constant-velocity idm pdm-closed; do
  for mode in nr r; do
    model=(); [ "$planner" = tddm ] && model=(--model "$D/model")
    $T simulate --planner "$planner" "${model[@]}" --scenarios "$D/split/scenarios.h5" --mode "$mode" \
      --out "$D/sim/${planner}_${mode}" --jobs 2 --renders 3 > /dev/null
  done
done
# The shipped model (models/tddm-world, trained for longer than a demo can): what a trained TDDM does.
if [ -f models/tddm-world/config.json ]; then
  stamp "closed-loop evaluation of the shipped model models/tddm-world on $D/split"
  for mode in nr r; do
    $T simulate --planner tddm --model models/tddm-world --scenarios "$D/split/scenarios.h5" --mode "$mode" \
      --out "$D/sim/tddm-world_${mode}" --jobs 2 --renders 3 > /dev/null
  done
fi

stamp "report"
.venv/bin/python tools/demo_report.py "$D"
stamp "done: open $D/index.html"
