#!/usr/bin/env bash
# Closed loop (NR) on dev and dev2 of one kept checkpoint of a stage-2 run, the way issue 13's
# choices are made (diagnosis.md 5.10): RUN/eval-STEP/{model,dev,dev2}, one line of scores.
#
#   experiments/scaling/eval_two_stage.sh RUN_DIR STEP|last [JOBS]      (TDDM_BIN: the binary)
set -euo pipefail
cd "$(dirname "$0")/../.."
RUN=$1
STEP=$2
JOBS=${3:-2}
TDDM=${TDDM_BIN:-build/tddm}
OUT=$RUN/eval-$STEP
if [ "$STEP" = last ]; then "$TDDM" export --run "$RUN" --out "$OUT/model" > /dev/null
else "$TDDM" export --run "$RUN" --step "$STEP" --out "$OUT/model" > /dev/null; fi
experiments/scaling/eval_dev.sh "$OUT/model" "$OUT" "$JOBS" "$RUN" step "$STEP"
