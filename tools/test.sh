#!/usr/bin/env bash
# The whole test suite, in stages, each timed:
#   1. set-up (idempotent) and the release build (build/), then every CTest test;
#   2. the same suite built with clang under AddressSanitizer + UndefinedBehaviorSanitizer (build-san/,
#      the build that also holds the fuzzers), with the few tests listed in SANITIZE_SKIP left out;
#   3. a 10-second smoke run of every fuzz harness on its committed corpus (tools/fuzz.sh --smoke 10).
#   tools/test.sh [--no-sanitize]      --no-sanitize: stage 1 only (quick local runs)
set -euo pipefail
cd "$(dirname "$0")/.."
SANITIZE=1
for arg in "$@"; do
  case "$arg" in
    --no-sanitize) SANITIZE=0 ;;
    *) echo "tools/test.sh: unknown option '$arg' (--no-sanitize)" >&2; exit 2 ;;
  esac
done

T0=$SECONDS
stage_start=$SECONDS
stage() {  # stage NAME: prints the minutes the stage before took
  local now=$SECONDS
  [ -n "${STAGE:-}" ] && printf 'test.sh: stage "%s" took %.1f min\n' "$STAGE" "$(awk "BEGIN{print ($now - $stage_start) / 60}")"
  STAGE=$1 stage_start=$now
  [ "$1" = end ] || echo "test.sh: stage \"$1\""
}

# Tests run side by side, one per core, each single-threaded (OMP_NUM_THREADS=1): OpenMP and Eigen
# thread teams oversubscribed across concurrent tests stall at every barrier. Tests of thread-count
# independence set their own counts.
stage "set-up and build"
tools/setup.sh
stage "suite"
OMP_NUM_THREADS=1 ctest --test-dir build --output-on-failure -j"$(nproc)" --timeout 900

if [ "$SANITIZE" = 1 ]; then
  # Left out under the sanitizers, each for a reason outside our code (at most 5; docs/reliability.md):
  #   mpi_*: OpenMPI's own allocations at MPI_Init and MPI_Finalize are reported by LeakSanitizer
  #          (inside libmpi and libpmix, not ours), and no suppression files are used.
  #   pytorch_roundtrip: needs PyTorch, which CI does not install (it skips in stage 1 too).
  #   ParallelForOrdered.ReportsTheLowestFailingIndexWhateverTheThreads: LeakSanitizer reports 4.3 kB
  #          allocated inside LLVM 14.0.6's libomp (__kmp_fork_call -> ___kmp_allocate) as the test
  #          switches between teams of 1, 2, 3 and 8 threads; every frame below our call is libomp's.
  #   ShippedModels.EveryFolderLoadsAndPlansItsCheckSceneAsCommitted: its committed plans are gcc -O3's
  #          floating-point results; clang -O2 rounds differently (by up to 0.84 m at 8 s), which is not
  #          a memory or UB finding. Every other ShippedModels test runs.
  #   H5Chunks.ADamagedAttributeHeaderIsRefusedNotParsed: libhdf5 1.10.8 leaks the H5O_t (424 bytes,
  #          allocated under H5F_open) of every object header that fails its checksum, whichever call
  #          loads it (H5Oget_info2, H5Gopen2; reproduced with a 20-line C program against libhdf5
  #          alone). The refusal it tests is HDF5's checksum; every other H5Chunks/H5Headers test runs.
  SANITIZE_SKIP='^(mpi_.*|pytorch_roundtrip|ParallelForOrdered\.ReportsTheLowestFailingIndexWhateverTheThreads|ShippedModels\.EveryFolderLoadsAndPlansItsCheckSceneAsCommitted|H5Chunks\.ADamagedAttributeHeaderIsRefusedNotParsed)$'
  stage "sanitizer build (clang, ASan + UBSan)"
  if [ ! -f build-san/CMakeCache.txt ]; then
    CC=clang CXX=clang++ cmake -S . -B build-san -DCMAKE_BUILD_TYPE=RelWithDebInfo -DTDDM_SANITIZE=ON -DTDDM_FUZZ=ON -DTDDM_PYTHON_MODULE=OFF \
      > build-san.configure.log 2>&1 || { cat build-san.configure.log; exit 1; }
  fi
  cmake --build build-san -j"$(nproc)" > build-san.log 2>&1 || { tail -40 build-san.log; exit 1; }
  stage "suite under the sanitizers"
  # halt_on_error: the first finding fails the test that made it (the build also sets no-recover).
  ASAN_OPTIONS=halt_on_error=1:abort_on_error=0:detect_stack_use_after_return=1 \
  UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 \
  OMP_NUM_THREADS=1 ctest --test-dir build-san --output-on-failure -j"$(nproc)" --timeout 1800 -E "$SANITIZE_SKIP"
  stage "fuzz smoke (10 s per harness)"
  tools/fuzz.sh --smoke 10
fi
stage end
printf 'test.sh: all stages passed in %.1f min\n' "$(awk "BEGIN{print ($SECONDS - $T0) / 60}")"
