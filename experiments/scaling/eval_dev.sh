#!/usr/bin/env bash
# Closed loop (NR) of one model folder on dev and dev2, the splits issue 13's and 14's choices are
# made on (diagnosis.md 5.10): OUT/{dev,dev2}, then one line of scores, after any PREFIX words.
#
#   experiments/scaling/eval_dev.sh MODEL_DIR OUT_DIR [JOBS] [PREFIX ...]      (TDDM_BIN: the binary)
set -euo pipefail
cd "$(dirname "$0")/../.."
[ $# -ge 2 ] || { echo "usage: eval_dev.sh MODEL_DIR OUT_DIR [JOBS] [PREFIX ...]" >&2; exit 2; }
MODEL=$1 OUT=$2
JOBS=${3:-2}
shift $(( $# >= 3 ? 3 : 2 ))
TDDM=${TDDM_BIN:-build/tddm}
for split in dev dev2; do
  [ -f "runs/baselines/splits/$split/scenarios.h5" ] || "$TDDM" split --name "$split" --out "runs/baselines/splits/$split" --jobs "$JOBS"
  "$TDDM" simulate --planner tddm --model "$MODEL" --scenarios "runs/baselines/splits/$split/scenarios.h5" --mode nr \
    --out "$OUT/$split" --jobs "$JOBS" > /dev/null
done
python3 - "$OUT" "$@" <<'PY'
import json, sys
out, prefix = sys.argv[1], sys.argv[2:]
s = {k: json.load(open(f"{out}/{k}/summary.json")) for k in ("dev", "dev2")}
n = {k: len(open(f"{out}/{k}/results.jsonl").read().splitlines()) for k in s}
both = sum(s[k]["score"] * n[k] for k in s) / sum(n.values())
print(*prefix, "dev", round(s["dev"]["score"], 2), "dev2", round(s["dev2"]["score"], 2), "dev+dev2", round(both, 2))
PY
