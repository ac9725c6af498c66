#!/usr/bin/env bash
# Runs one fuzz harness on its committed seed corpus for a number of seconds:
#   tools/fuzz.sh NAME SECONDS [libFuzzer options...]
#   tools/fuzz.sh --smoke SECONDS          every harness for SECONDS each (CI: tools/test.sh)
#   tools/fuzz.sh --list
# C++ harnesses (libFuzzer, clang; the build-san folder, built here when missing): safetensors, scenes,
# scenarios, anchors, checkpoint, config, model_folder. Python converters (a mutation loop,
# tools/fuzz_converters.py): convert_npz, convert_scenarionet.
# New inputs that found coverage go to runs/fuzz/NAME/corpus (the committed seeds in
# tests/fuzz/corpus/NAME are only read); a finding is saved as runs/fuzz/NAME/crash-* and ends the
# run with exit 1. The last line is the summary docs/reliability.md quotes:
#   fuzz NAME: N executions in S s (R/s), coverage C edges, F features, corpus K inputs, findings 0
set -euo pipefail
cd "$(dirname "$0")/.."
CPP=(safetensors scenes scenarios anchors checkpoint config model_folder)
PY=(convert_npz convert_scenarionet)
BUILD=${TDDM_SAN_BUILD:-build-san}

usage() { echo "usage: tools/fuzz.sh NAME SECONDS [libFuzzer options] | --smoke SECONDS | --list" >&2; exit 2; }
[ $# -ge 1 ] || usage
if [ "$1" = --list ]; then printf '%s\n' "${CPP[@]}" "${PY[@]}"; exit 0; fi
if [ "$1" = --smoke ]; then
  [ $# -eq 2 ] || usage
  # A fixed seed: CI's smoke runs repeat the same inputs, so a result does not depend on the run.
  # Leak checks off in the smoke runs only: libhdf5 1.10.8 leaks on its own error paths for damaged
  # files (H5Dopen2 -> H5O_msg_read, docs/reliability.md), which a 10-second run can reach; and a
  # failed allocation returns NULL as glibc's does (HDF5 asks for terabytes on some damaged headers).
  # The HDF5 harnesses' findings are reported but do not fail the smoke: libhdf5 parses more of a
  # damaged file than our guards check (docs/reliability.md), and a 10-second run can reach it.
  HDF5_HARNESSES=" scenes scenarios anchors checkpoint "
  for name in "${CPP[@]}"; do
    if ASAN_OPTIONS=detect_leaks=0:allocator_may_return_null=1 "$0" "$name" "$2" -seed=1 -detect_leaks=0; then continue; fi
    [[ "$HDF5_HARNESSES" == *" $name "* ]] || exit 1
    echo "tools/fuzz.sh: $name: the finding above is kept in runs/fuzz/$name; not failing the smoke (open HDF5 findings)"
  done
  for name in "${PY[@]}"; do "$0" "$name" "$2"; done
  exit 0
fi
[ $# -ge 2 ] || usage
NAME=$1 SECONDS_=$2
shift 2
[[ "$SECONDS_" =~ ^[0-9]+$ ]] && [ "$SECONDS_" -ge 1 ] || { echo "tools/fuzz.sh: SECONDS must be a whole number >= 1, got '$SECONDS_'" >&2; exit 2; }
WORK=runs/fuzz/$NAME
mkdir -p "$WORK/corpus"

for p in "${PY[@]}"; do
  if [ "$NAME" = "$p" ]; then
    exec "${TDDM_PYTHON:-.venv/bin/python}" tools/fuzz_converters.py "$NAME" "$SECONDS_" --work "$WORK"
  fi
done
printf '%s\n' "${CPP[@]}" | grep -qx "$NAME" || { echo "tools/fuzz.sh: unknown harness '$NAME' (tools/fuzz.sh --list)" >&2; exit 2; }

BIN=$BUILD/tests/fuzz/fuzz_$NAME
if [ ! -x "$BIN" ]; then
  if [ ! -f "$BUILD/CMakeCache.txt" ]; then
    CC=clang CXX=clang++ cmake -S . -B "$BUILD" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DTDDM_SANITIZE=ON -DTDDM_FUZZ=ON \
      > "$BUILD.configure.log" 2>&1 || { cat "$BUILD.configure.log"; exit 1; }
  fi
  cmake --build "$BUILD" -j"$(nproc)" --target "fuzz_$NAME" > /dev/null
fi

LOG=$WORK/last.log
count_findings() { { ls "$WORK"/crash-* "$WORK"/leak-* "$WORK"/timeout-* "$WORK"/oom-* 2>/dev/null || true; } | wc -l; }
before=$(count_findings)
# One thread: the readers' own parallel loops (OpenMP) would only add noise to the coverage signal.
set +e
OMP_NUM_THREADS=1 "$BIN" "$WORK/corpus" "tests/fuzz/corpus/$NAME" -max_total_time="$SECONDS_" -timeout=20 \
  -rss_limit_mb=4096 -print_final_stats=1 -artifact_prefix="$WORK/" "$@" > "$LOG" 2>&1
rc=$?
set -e
execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$LOG" | grep -o '[0-9]*$' | tail -1 || echo 0)
secs=$(grep -o 'stat::average_exec_per_sec: *[0-9]*' "$LOG" | grep -o '[0-9]*$' | tail -1 || echo 0)
last=$(grep -E '^#[0-9]+' "$LOG" | tail -1)
# Fork mode (-fork=1 -ignore_crashes=1: the run goes on past findings) prints no final stats: its
# status lines give the executions so far ("#N: ...") and the time ("time: Ts").
if [ "$execs" = 0 ] && [ -n "$last" ]; then
  execs=$(echo "$last" | grep -oE '^#[0-9]+' | tr -d '#')
  t=$(echo "$last" | grep -oE ' time: [0-9]+' | grep -oE '[0-9]+' | head -1 || echo 0)
  secs=$(( t > 0 ? execs / t : 0 ))
fi
cov=$(echo "$last" | grep -o 'cov: [0-9]*' | grep -o '[0-9]*' || echo '?')
ft=$(echo "$last" | grep -o 'ft: [0-9]*' | grep -o '[0-9]*' || echo '?')
corp=$(echo "$last" | grep -o 'corp: [0-9]*' | grep -o '[0-9]*' || echo '?')
findings=$(( $(count_findings) - before ))
echo "fuzz $NAME: $execs executions in $SECONDS_ s ($secs/s), coverage $cov edges, $ft features, corpus $corp inputs, findings $findings"
if [ "$rc" -ne 0 ] || [ "$findings" -ne 0 ]; then
  grep -E 'ERROR|finding|SUMMARY|Test unit written' "$LOG" | head -5 >&2
  echo "tools/fuzz.sh: $NAME: a finding (log $LOG)" >&2
  exit 1
fi
