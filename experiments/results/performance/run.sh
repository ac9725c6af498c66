#!/bin/bash
# Side-by-side on an idle machine: the binary before a change (OLD) and after it (NEW), one after the
# other, and the PyTorch reference (tools/setup.sh --torch) in the NEW rows. Outputs in $OUT.
#   OLD: a build of the commit before (git worktree add /tmp/old COMMIT; cmake ...; --target tddm)
#   NEW: this build.  The 2026-12-24 run: OLD = 3d2358e (before the fused attention and register tiles,
#   its bench/peak.cpp patched with the sizing fix of 4b8f40a so that it does not hang), NEW = main.
set -u
OUT=${OUT:-/tmp/perf}
mkdir -p "$OUT"
OLD=${OLD:-/tmp/old/build/tddm} NEW=${NEW:-build/tddm}
cd "$(dirname "$0")/../../.."
export PATH=$PWD/.venv/bin:$PATH
{ lscpu | grep "Model name"; grep -m1 "cpu MHz" /proc/cpuinfo; date; } > "$OUT/cpu.txt"
$NEW bench peak > "$OUT/peak.txt" 2>&1
$OLD bench ops > "$OUT/ops_old.txt" 2>&1
$NEW bench ops --torch > "$OUT/ops_new.txt" 2>&1
for b in 32 64; do
  $OLD bench model --config configs/model/small.json --batch $b > "$OUT/small_b${b}_old.txt" 2>&1
  $NEW bench model --config configs/model/small.json --batch $b --torch --load > "$OUT/small_b${b}_new.txt" 2>&1
done
$OLD bench model --config configs/model/paper.json --batch 32 > "$OUT/paper_b32_old.txt" 2>&1
$NEW bench model --config configs/model/paper.json --batch 32 --torch --load > "$OUT/paper_b32_new.txt" 2>&1
$OLD bench plan --model models/tddm-world --calls 100 > "$OUT/plan_old.txt" 2>&1
$NEW bench plan --model models/tddm-world --calls 100 --load --torch > "$OUT/plan_new.txt" 2>&1
$NEW bench model --config configs/model/small.json --profile --threads 1 > "$OUT/profile_small.txt" 2>&1
$NEW bench model --config configs/model/paper.json --profile --threads 1 > "$OUT/profile_paper.txt" 2>&1
date >> "$OUT/cpu.txt"
echo done > "$OUT/DONE"
