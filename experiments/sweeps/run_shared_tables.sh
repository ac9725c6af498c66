#!/usr/bin/env bash
# The paper's Tables 4, 2 and 3 under the shared-encoder protocol (experiments/results/ablations.md):
# every cell trains a fresh decoder for 8000 steps on models/tddm-world's frozen encoders
# (configs/train/sweep_decoder.json), 3 seeds. Resumable: run it again and every finished
# (cell, seed) is skipped, a killed training resumes from its checkpoint.
#   experiments/sweeps/run_shared_tables.sh [TDDM_BIN]
# The seed-spread probe (experiments/sweeps/spread-decoder-8000) trained the id6 / N = 4 / w = 1.25
# cell already: its run folders are copied into each table's folder first, so those trainings are
# reused (a run folder is named by the hash of its resolved training config).
set -euo pipefail
cd "$(dirname "$0")/../.."
TDDM=${1:-build/tddm}
SWEEPS=experiments/sweeps
COMMON=(--seeds 3 --quiet)
grep -m1 "model name" /proc/cpuinfo

# sweep ARGS...: every cell one after another, each training on both cores.
in_turn() { "$TDDM" sweep "$@" "${COMMON[@]}" --jobs 2 --threads 2; }
reuse_probe() {  # DIR: the probe's trained models, if any, as DIR's
  mkdir -p "$1/runs"
  for run in "$SWEEPS"/spread-decoder-8000/runs/*/; do
    [ -f "$run/model/config.json" ] || continue
    [ -e "$1/runs/$(basename "$run")" ] || cp -r "$run" "$1/runs/"
  done
}

# Table 4: the CFG scale is sampler-only, so this is evaluation only (one training per seed).
reuse_probe "$SWEEPS/table4-shared"
in_turn --config configs/train/sweep_decoder.json --grid inference.cfg_scale=0.75,1.0,1.25,1.5,1.75 \
  --eval val14,test14-hard --modes nr --baseline inference.cfg_scale=1.25 --out "$SWEEPS/table4-shared"

# Table 2: presets id1..id6 (id5 and id6 differ only in inference.asymmetric_cfg: one training); R for
# id1 and id6. results.md reports every cell of the ledger, whichever call wrote it last.
PRESETS=$(ls configs/ablation/shared/id*.json | paste -sd,)
reuse_probe "$SWEEPS/table2-shared"
in_turn --preset "$PRESETS" --eval val14,test14-hard --modes nr --baseline id6 --out "$SWEEPS/table2-shared"
in_turn --preset configs/ablation/shared/id1.json,configs/ablation/shared/id6.json --eval val14,test14-hard \
  --modes r --baseline id6 --out "$SWEEPS/table2-shared"

# Table 3: the token count N (groups 2; N = 1 has one group).
reuse_probe "$SWEEPS/table3-shared"
in_turn --config configs/train/sweep_decoder.json --grid model.decoder.segments=1,2,4,8,16 \
  --eval val14,test14-hard --modes nr --baseline model.decoder.segments=4 --out "$SWEEPS/table3-shared"
