#!/usr/bin/env bash
# Evaluates a TDDM model folder and writes one markdown file of its figures (what a model card cites):
#   closed loop on each split, NR and R, with 95 % bootstrap intervals, next to constant velocity, IDM
#   and PDM-Closed on the same scenarios; per scenario type; open loop on synthetic validation scenes
#   and on the recorded scenes of ../shared/realdata (converted; skipped where that folder is absent).
#
#   experiments/results/make_tddm_eval.sh MODEL_DIR SPLITS OUT_MD [WORK_DIR] [JOBS]
#
# SPLITS: comma-separated split names of experiments/splits (val14,test14-random,test14-hard). Splits and
# baseline runs live in runs/baselines (built when missing; every run is deterministic, so reusing
# them reproduces the same numbers; REUSE_TDDM=1 also keeps finished TDDM runs, closed and open loop, of the same MODEL_DIR). VAL_SCENES (environment) picks the open-loop validation scenes
# (default: the world recipe's validation set, every VAL_EVERY-th sample). Example:
#   experiments/results/make_tddm_eval.sh models/tddm-world val14,test14-random,test14-hard \
#       experiments/results/tddm_world.md
set -euo pipefail
cd "$(dirname "$0")/../.."
[ $# -ge 3 ] || { echo "usage: make_tddm_eval.sh MODEL_DIR SPLITS OUT_MD [WORK_DIR] [JOBS]" >&2; exit 2; }
MODEL=$1
SPLITS=$2
OUT=$3
WORK=${4:-runs/tddm_eval/$(basename "$MODEL")}
JOBS=${5:-2}
VAL=${VAL_SCENES:-cache/world/world-201-140/scenes.h5}
VAL_EVERY=${VAL_EVERY:-7}   # every 7th validation sample: 600 of 4200, spread over all 140 scenarios
BASE=runs/baselines
TDDM=build/tddm
PY=${TDDM_PYTHON:-.venv/bin/python}
[ -x "$TDDM" ] || { echo "make_tddm_eval: no $TDDM (build it first)" >&2; exit 1; }
[ -f "$MODEL/config.json" ] || { echo "make_tddm_eval: no model folder $MODEL (tddm export)" >&2; exit 1; }
mkdir -p "$WORK"
same_model() { cmp -s "$1/model.safetensors" "$MODEL/model.safetensors" && cmp -s "$1/config.json" "$MODEL/config.json"; }

for split in ${SPLITS//,/ }; do
  [ -f "$BASE/splits/$split/scenarios.h5" ] || "$TDDM" split --name "$split" --out "$BASE/splits/$split" --jobs "$JOBS"
  for mode in nr r; do
    for p in constant-velocity idm pdm-closed; do
      [ -f "$BASE/$split/$p-$mode/summary.json" ] && grep -q score_ci95 "$BASE/$split/$p-$mode/summary.json" ||
        "$TDDM" simulate --planner "$p" --scenarios "$BASE/splits/$split/scenarios.h5" --mode "$mode" \
          --out "$BASE/$split/$p-$mode" --jobs "$JOBS" > /dev/null
    done
    SUM="$WORK/$split/tddm-$mode/summary.json"
    # REUSE_TDDM=1 keeps a finished run whose model folder holds the same weights and config (runs are
    # deterministic, so it is the run this model gives).
    [ "${REUSE_TDDM:-0}" = 1 ] && [ -f "$SUM" ] && same_model "$("$PY" -c "import json,sys;print(json.load(open(sys.argv[1]))['model'])" "$SUM")" ||
      "$TDDM" simulate --planner tddm --model "$MODEL" --scenarios "$BASE/splits/$split/scenarios.h5" --mode "$mode" \
        --out "$WORK/$split/tddm-$mode" --jobs "$JOBS" --renders 4 > /dev/null
    echo "make_tddm_eval: $split $mode done"
  done
done

# REUSE_TDDM=1 also keeps a finished open-loop run of the same weights (open_loop.json names its model).
reusable_open_loop() {
  [ "${REUSE_TDDM:-0}" = 1 ] && [ -f "$1/open_loop.json" ] &&
    same_model "$("$PY" -c "import json,sys;print(json.load(open(sys.argv[1]))['model'])" "$1/open_loop.json")"
}
if [ -f "$VAL" ]; then
  reusable_open_loop "$WORK/open_loop_val" ||
    "$TDDM" evaluate --model "$MODEL" --scenes "$VAL" --every "$VAL_EVERY" --jobs "$JOBS" --out "$WORK/open_loop_val" > /dev/null
fi
REAL=../shared/realdata/scenarionet
if [ -d "$REAL" ]; then
  REALDIR=runs/realdata/$(sha256sum tools/convert_scenarionet.py | cut -c1-12)  # a changed converter converts anew
  [ -f "$REALDIR/scenes.h5" ] || "$PY" tools/convert_scenarionet.py --in "$REAL" --out "$REALDIR" --tddm "$TDDM"
  reusable_open_loop "$WORK/open_loop_real" ||
    "$TDDM" evaluate --model "$MODEL" --scenes "$REALDIR/scenes.h5" --jobs "$JOBS" --out "$WORK/open_loop_real" > /dev/null
fi

mkdir -p "$(dirname "$OUT")"
"$PY" experiments/results/eval_table.py "$WORK" "$BASE" "$MODEL" "$SPLITS" > "$OUT.tmp"
mv "$OUT.tmp" "$OUT"
echo "wrote $OUT"
