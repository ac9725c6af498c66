#!/usr/bin/env bash
# The bits a refactor must not move: a short training (configs/train/tiny.json, 60 steps), its export,
# an open-loop evaluation and a closed-loop simulation, printed as one digest. Run it with the binary
# before and after a change, on the same machine (other CPUs round differently), and diff the two:
#   tools/pin_behaviour.sh OLD_BINARY /tmp/pin_old > old.txt
#   tools/pin_behaviour.sh build/tddm /tmp/pin_new > new.txt && diff old.txt new.txt
set -euo pipefail
[ $# -eq 2 ] || { echo "usage: pin_behaviour.sh TDDM_BINARY WORK_DIR" >&2; exit 2; }
B=$(realpath "$1")
O=$2
cd "$(dirname "$0")/.."
PY=${TDDM_PYTHON:-.venv/bin/python}
rm -rf "$O"
mkdir -p "$O"
"$B" train --config configs/train/tiny.json --out "$O/run" steps=60 log.progress=false > "$O/train.log" 2>&1
# --checkpoint: the old name of --run, which the binaries before and after that rename both read
"$B" export --checkpoint "$O/run" --out "$O/model" > "$O/export.log" 2>&1
"$B" evaluate --model "$O/model" --scenes cache/tiny/world-12-14/scenes.h5 --every 5 --jobs 2 --out "$O/ol" > /dev/null 2>&1
"$B" simulate --planner tddm --model "$O/model" --scenarios cache/tiny/world-12-14/scenarios.h5 --mode nr --limit 4 \
  --jobs 2 --out "$O/cl" > /dev/null 2>&1
echo "weights $(sha256sum "$O/model/model.safetensors" | cut -c1-16)"
"$PY" - "$O" <<'PY'
import json, sys
o = sys.argv[1]
last = [json.loads(l) for l in open(f"{o}/run/metrics.jsonl")][-1]
last.pop("samples_per_s")
print("training", json.dumps(last, sort_keys=True))
print("open loop", json.dumps(json.load(open(f"{o}/ol/open_loop.json"))["tddm"]["all"], sort_keys=True))
print("closed loop", repr(json.load(open(f"{o}/cl/summary.json"))["score"]))
PY
