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
for split in dev dev2; do
  [ -f "runs/baselines/splits/$split/scenarios.h5" ] || "$TDDM" split --name "$split" --out "runs/baselines/splits/$split" --jobs "$JOBS"
  "$TDDM" simulate --planner tddm --model "$OUT/model" --scenarios "runs/baselines/splits/$split/scenarios.h5" --mode nr \
    --out "$OUT/$split" --jobs "$JOBS" > /dev/null
done
python3 - "$RUN" "$STEP" "$OUT" <<'PY'
import json, sys
run, step, out = sys.argv[1:]
s = {k: json.load(open(f"{out}/{k}/summary.json")) for k in ("dev", "dev2")}
n = {k: len(open(f"{out}/{k}/results.jsonl").read().splitlines()) for k in s}
both = sum(s[k]["score"] * n[k] for k in s) / sum(n.values())
print(run, "step", step, "dev", round(s["dev"]["score"], 2), "dev2", round(s["dev2"]["score"], 2), "dev+dev2", round(both, 2))
PY
