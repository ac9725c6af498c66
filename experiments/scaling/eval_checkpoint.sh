#!/usr/bin/env bash
# Exports one kept checkpoint of a run and measures it where choices are made: closed loop on the dev
# split (NR, and R with MODES="nr r"), open loop on every VAL_EVERY-th validation scene (300 of 4200),
# and the lateral-shift probe. Writes RUN/eval-STEP/{dev-nr,dev-r,open_loop,probe.md}.
#
#   experiments/scaling/eval_checkpoint.sh RUN_DIR STEP [JOBS]
set -euo pipefail
cd "$(dirname "$0")/../.."
RUN=$1
STEP=$2
JOBS=${3:-2}
MODES=${MODES:-nr}
VAL=${VAL_SCENES:-cache/world/world-201-140/scenes.h5}
VAL_EVERY=${VAL_EVERY:-14}
DEV=runs/baselines/splits/dev/scenarios.h5
TDDM=build/tddm
OUT=$RUN/eval-$STEP
[ -f "$DEV" ] || "$TDDM" split --name dev --out runs/baselines/splits/dev --jobs "$JOBS"
if [ "$STEP" = last ]; then "$TDDM" export --run "$RUN" --out "$OUT/model"
else "$TDDM" export --run "$RUN" --step "$STEP" --out "$OUT/model"; fi
for mode in $MODES; do
  "$TDDM" simulate --planner tddm --model "$OUT/model" --scenarios "$DEV" --mode "$mode" --out "$OUT/dev-$mode" \
    --jobs "$JOBS" --renders 6 > /dev/null
done
"$TDDM" evaluate --model "$OUT/model" --scenes "$VAL" --every "$VAL_EVERY" --jobs "$JOBS" --out "$OUT/open_loop" > /dev/null
"$TDDM" probe --model "$OUT/model" --scenes "$VAL" --samples 256 > "$OUT/probe.md"
python3 -c "import json; s=json.load(open('$OUT/dev-nr/summary.json')); print('$RUN step $STEP dev NR', round(s['score'],2), s['score_ci95'])"
