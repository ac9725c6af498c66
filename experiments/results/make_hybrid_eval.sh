#!/usr/bin/env bash
# Evaluates tddm-hybrid variants of a model folder on benchmark splits, NR and R, and writes one
# markdown table next to plain TDDM, PDM-Closed and IDM (95 % bootstrap intervals, the share of calls
# that returned a model proposal, per scenario type where a variant wins or loses against PDM-Closed).
#
#   experiments/results/make_hybrid_eval.sh MODEL_DIR SPLITS OUT_MD [WORK_DIR] [JOBS]
#
# VARIANTS (environment): space-separated NAME=OVERRIDES, overrides separated by ';', "-" for none;
# default "model=- model+pdm=centreline=true" (the planner's defaults, with and without PDM's
# centre-line proposals). experiments/results/hybrid.md was made on models/tddm-world (RPCL) with SPLITS
#   val14,test14-random,test14-hard and
#   VARIANTS="model=- paths=anchors=3;model_timing=false;idm_speed_factors=[0.2,0.4,0.6,0.8,1.0];idm_target=limit"
#   (TDDM_BIN=/tmp/tddm-eval, a copy of build/tddm), then a paths+pdm variant (paths + centreline=true) run
#   NR only by hand and the table remade with all three (docs/simulation.md); hybrid_S.md with the default VARIANTS and SPLITS
#   val14,test14-random,test14-hard,holdout on S (models/tddm-world-s); hybrid_T.md, on the model shipped
#   before it, with VARIANTS="model=- model+pdm=centreline=true wide60=anchors=0" (wide60 run NR only,
#   before the dev study chose 5 anchors). Baselines come from runs/baselines, plain TDDM from
# runs/tddm_eval/<model> (make_tddm_eval.sh; run where missing). Every run is deterministic. Example:
#   experiments/results/make_hybrid_eval.sh models/tddm-world val14,test14-random,test14-hard \
#       experiments/results/hybrid.md
set -euo pipefail
cd "$(dirname "$0")/../.."
[ $# -ge 3 ] || { echo "usage: make_hybrid_eval.sh MODEL_DIR SPLITS OUT_MD [WORK_DIR] [JOBS]" >&2; exit 2; }
MODEL=$1
SPLITS=$2
OUT=$3
WORK=${4:-runs/hybrid/$(basename "$MODEL")}
JOBS=${5:-2}
VARIANTS=${VARIANTS:-"model=- model+pdm=centreline=true"}
BASE=runs/baselines
PLAIN=runs/tddm_eval/$(basename "$MODEL")
TDDM=${TDDM_BIN:-build/tddm}  # TDDM_BIN: a copy, so that a rebuild during the run changes nothing
PY=${TDDM_PYTHON:-.venv/bin/python}
[ -x "$TDDM" ] || { echo "make_hybrid_eval: no $TDDM (build it first)" >&2; exit 1; }
[ -f "$MODEL/config.json" ] || { echo "make_hybrid_eval: no model folder $MODEL (tddm export)" >&2; exit 1; }

for mode in nr r; do  # every split's NR first: the headline figures
  for split in ${SPLITS//,/ }; do
    [ -f "$BASE/splits/$split/scenarios.h5" ] || "$TDDM" split --name "$split" --out "$BASE/splits/$split" --jobs "$JOBS"
    for p in idm pdm-closed; do
      [ -f "$BASE/$split/$p-$mode/summary.json" ] && grep -q score_ci95 "$BASE/$split/$p-$mode/summary.json" ||
        "$TDDM" simulate --planner "$p" --scenarios "$BASE/splits/$split/scenarios.h5" --mode "$mode" \
          --out "$BASE/$split/$p-$mode" --jobs "$JOBS" > /dev/null
    done
    [ -f "$PLAIN/$split/tddm-$mode/summary.json" ] ||
      "$TDDM" simulate --planner tddm --model "$MODEL" --scenarios "$BASE/splits/$split/scenarios.h5" --mode "$mode" \
        --out "$PLAIN/$split/tddm-$mode" --jobs "$JOBS" --renders 0 > /dev/null
    for v in $VARIANTS; do
      name=${v%%=*}
      overrides=${v#*=}
      args=()
      [ "$overrides" = "-" ] || IFS=';' read -r -a args <<< "$overrides"
      "$TDDM" simulate --planner tddm-hybrid --model "$MODEL" --scenarios "$BASE/splits/$split/scenarios.h5" \
        --mode "$mode" --out "$WORK/$split/$name-$mode" --jobs "$JOBS" --renders 4 "${args[@]}" > /dev/null
      echo "make_hybrid_eval: $split $mode $name done"
    done
  done
done

mkdir -p "$(dirname "$OUT")"
"$PY" experiments/results/hybrid_table.py "$WORK" "$BASE" "$PLAIN" "$SPLITS" "$VARIANTS" > "$OUT.tmp"
mv "$OUT.tmp" "$OUT"
echo "wrote $OUT"
