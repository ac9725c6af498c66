#!/usr/bin/env bash
# One model folder on what issue 14's choices are made on: open loop on the recorded scenes (the 4
# chosen, the 3 held out, all 7; TDDM beside constant velocity), the start-speed table of the chosen
# 4 (tools/start_speed.py), closed loop NR on the 7 recorded scenes, and with `dev` closed loop NR
# on dev + dev2 (experiments/scaling/eval_dev.sh).
#
#   experiments/scaling/eval_recorded_dev.sh MODEL_DIR OUT_DIR [dev]      (TDDM_BIN: the binary)
set -euo pipefail
cd "$(dirname "$0")/../.."
[ $# -ge 2 ] || { echo "usage: eval_recorded_dev.sh MODEL_DIR OUT_DIR [dev]" >&2; exit 2; }
MODEL=$1 OUT=$2
TDDM=${TDDM_BIN:-build/tddm}
PY=${TDDM_PYTHON:-.venv/bin/python}
REAL=../shared/realdata/scenarionet
[ -d "$REAL" ] || { echo "eval_recorded_dev: $REAL absent (the recorded scenes stay outside the repo)" >&2; exit 77; }
CHOSEN=nuscenes-scene-0061,nuscenes-scene-0553,nuscenes-scene-0796,waymo-eb4b91b10ca94ff2
WORK=runs/realdata/$(sha256sum tools/convert_scenarionet.py | cut -c1-12)  # as make_realdata.sh caches it
[ -f "$WORK/scenes.h5" ] || "$PY" tools/convert_scenarionet.py --in "$REAL" --out "$WORK" --tddm "$TDDM"
mkdir -p "$OUT"
"$TDDM" evaluate --model "$MODEL" --scenes "$WORK/scenes.h5" --by scenario --jobs 2 --out "$OUT/recorded" > /dev/null
"$TDDM" simulate --planner tddm --model "$MODEL" --scenarios "$WORK/scenarios.h5" --mode nr --out "$OUT/recorded-nr" \
  --jobs 2 > /dev/null
[ -f "$WORK/sim/idm-nr/summary.json" ] ||
  "$TDDM" simulate --planner idm --scenarios "$WORK/scenarios.h5" --mode nr --out "$WORK/sim/idm-nr" --jobs 2 > /dev/null
"$PY" - "$OUT" "$WORK" "$CHOSEN" <<'PY'
import json, sys
out, work, chosen = sys.argv[1], sys.argv[2], sys.argv[3].split(",")
d = json.load(open(f"{out}/recorded/open_loop.json"))
scenes = [k for k in d["tddm"] if k != "all"]
groups = (("chosen 4", chosen), ("held-out 3", [s for s in scenes if s not in chosen]), ("all 7", scenes))
keys = ("ade_2s", "ade_8s", "collision_rate", "off_lane_rate")
def mean(planner, ids):
    n = sum(d[planner][i]["samples"] for i in ids)
    return [sum(d[planner][i][k] * d[planner][i]["samples"] for i in ids) / n for k in keys]
print("| scenes | TDDM ADE 2s | ADE 8s | collision | off-lane | CV ADE 2s | ADE 8s | collision | off-lane |")
print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
for name, ids in groups:
    print(f"| {name} | " + " | ".join(f"{v:.3f}" for v in mean("tddm", ids) + mean("constant-velocity", ids)) + " |")
score = {}
for name, folder in (("tddm", f"{out}/recorded-nr"), ("idm", f"{work}/sim/idm-nr")):
    score[name] = {json.loads(l)["id"]: 100 * json.loads(l)["score"] for l in open(f"{folder}/results.jsonl")}
print("closed loop NR: " + ", ".join(f"{s[-4:]} {score['tddm'][s]:.1f} (IDM {score['idm'][s]:.1f})" for s in score["tddm"]))
print(f"TDDM at or above IDM on {sum(score['tddm'][s] >= score['idm'][s] for s in score['tddm'])} of {len(score['tddm'])};"
      f" mean {sum(score['tddm'].values()) / len(score['tddm']):.1f} against {sum(score['idm'].values()) / len(score['idm']):.1f}")
PY
"$PY" tools/start_speed.py "$OUT/recorded/plans.csv" --scenarios "$CHOSEN"
if [ "${3:-}" = dev ]; then experiments/scaling/eval_dev.sh "$MODEL" "$OUT" 2; fi
