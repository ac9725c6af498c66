#!/usr/bin/env bash
# The recorded scenes of ../shared/realdata against the generated world, and every planner on them:
#   1. the scene tensors compared feature by feature (SVG histograms in experiments/results/realdata/):
#      all 7 scenes, the 4 the world's widening was chosen from, and the 3 held out;
#   2. open loop per scene (TDDM, constant velocity) with each MODEL given;
#   3. closed loop per scene, NR and R, for log replay, constant velocity, IDM, PDM-Closed and TDDM.
#
#   experiments/results/make_realdata.sh OUT_MD MODEL_DIR [MODEL_DIR ...]
#
# The first model is the one the closed-loop table reports. Conversions are cached under
# runs/realdata/<hash of the converter>, so a changed converter never reuses stale tensors.
set -euo pipefail
cd "$(dirname "$0")/../.."
[ $# -ge 2 ] || { echo "usage: make_realdata.sh OUT_MD MODEL_DIR [MODEL_DIR ...]" >&2; exit 2; }
OUT=$1; shift
REAL=../shared/realdata/scenarionet
[ -d "$REAL" ] || { echo "make_realdata: $REAL absent (the recorded scenes stay outside the repo)" >&2; exit 77; }
TDDM=build/tddm
PY=${TDDM_PYTHON:-.venv/bin/python}
GEN=${GEN_SCENES:-cache/world/world-201-140/scenes.h5}
CHOSEN=nuscenes-scene-0061,nuscenes-scene-0553,nuscenes-scene-0796,waymo-eb4b91b10ca94ff2
HELD=nuscenes-scene-0757,nuscenes-scene-0916,nuscenes-scene-1094
WORK=runs/realdata/$(sha256sum tools/convert_scenarionet.py | cut -c1-12)
[ -f "$WORK/scenes.h5" ] || "$PY" tools/convert_scenarionet.py --in "$REAL" --out "$WORK" --tddm "$TDDM"
FIG=experiments/results/realdata
mkdir -p "$FIG"
[ -f "$GEN" ] && {
  "$PY" tools/compare_scenes.py --a "$WORK/scenes.h5" --b "$GEN" --out "$FIG" > "$WORK/compare_all.md"
  "$PY" tools/compare_scenes.py --a "$WORK/scenes.h5" --a-scenes "$CHOSEN" --a-name "recorded (chosen 4)" --b "$GEN" \
    --out "$FIG" --prefix chosen_ > "$WORK/compare_chosen.md"
  "$PY" tools/compare_scenes.py --a "$WORK/scenes.h5" --a-scenes "$HELD" --a-name "recorded (held-out 3)" --b "$GEN" \
    --out "$FIG" --prefix held_ > "$WORK/compare_held.md"
}
for model in "$@"; do
  name=$(echo "${model%/}" | tr / _)  # the path, so that two folders named "model" stay apart
  "$TDDM" evaluate --model "$model" --scenes "$WORK/scenes.h5" --by scenario --jobs 2 --out "$WORK/open_loop/$name" > /dev/null
done
for mode in nr r; do
  for p in log-replay constant-velocity idm pdm-closed; do
    "$TDDM" simulate --planner "$p" --scenarios "$WORK/scenarios.h5" --mode "$mode" --out "$WORK/sim/$p-$mode" --jobs 2 > /dev/null
  done
  "$TDDM" simulate --planner tddm --model "$1" --scenarios "$WORK/scenarios.h5" --mode "$mode" --out "$WORK/sim/tddm-$mode" \
    --jobs 2 --renders 7 > /dev/null
done
"$PY" experiments/results/realdata_table.py "$WORK" "$CHOSEN" "$HELD" "$@" > "$OUT.tmp"
mv "$OUT.tmp" "$OUT"
echo "wrote $OUT"
