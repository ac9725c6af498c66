#!/bin/bash
mkdir -p "${OUT:-/tmp/perf}"
# Side-by-side: the binary before issue 22's changes (OLD) and after (NEW), one after the other, idle machine.
# OLD: a build of commit bf13d11 (git worktree add /tmp/old bf13d11; cmake ...; --target tddm); NEW: this build.
OLD=${OLD:-/tmp/old/build/tddm} NEW=${NEW:-build/tddm}
cd "$(dirname "$0")/../../.."
export PATH=$PWD/.venv/bin:$PATH
lscpu | grep "Model name" > ${OUT:-/tmp/perf}/cpu.txt; date >> ${OUT:-/tmp/perf}/cpu.txt
$NEW bench peak > ${OUT:-/tmp/perf}/peak.txt 2>&1
$NEW bench ops > ${OUT:-/tmp/perf}/ops_new.txt 2>&1
$OLD bench ops > ${OUT:-/tmp/perf}/ops_old.txt 2>&1
for b in 32 64; do
  $OLD bench model --config configs/model/small.json --batch $b > ${OUT:-/tmp/perf}/small_b${b}_old.txt 2>&1
  $NEW bench model --config configs/model/small.json --batch $b --torch --load > ${OUT:-/tmp/perf}/small_b${b}_new.txt 2>&1
done
$OLD bench model --config configs/model/paper.json --batch 32 > ${OUT:-/tmp/perf}/paper_b32_old.txt 2>&1
$NEW bench model --config configs/model/paper.json --batch 32 --torch --load > ${OUT:-/tmp/perf}/paper_b32_new.txt 2>&1
$OLD bench plan --model models/tddm-world --calls 100 > ${OUT:-/tmp/perf}/plan_old.txt 2>&1
( sh -c 'while :; do :; done' & echo $! > ${OUT:-/tmp/perf}/busy.pid; wait ) &
sleep 0.5
$OLD bench plan --model models/tddm-world --calls 100 > ${OUT:-/tmp/perf}/plan_old_loaded.txt 2>&1
kill $(cat ${OUT:-/tmp/perf}/busy.pid)
$NEW bench plan --model models/tddm-world --calls 100 --load --torch > ${OUT:-/tmp/perf}/plan_new.txt 2>&1
$NEW bench model --config configs/model/small.json --profile --threads 1 > ${OUT:-/tmp/perf}/profile_small.txt 2>&1
date >> ${OUT:-/tmp/perf}/cpu.txt
echo done > ${OUT:-/tmp/perf}/DONE
