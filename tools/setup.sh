#!/usr/bin/env bash
# All set-up on a fresh Debian (12) machine, as root: system packages, the Python tooling venv, the build.
# Idempotent: what is there already is kept. Options: --torch also installs PyTorch (reference scripts),
# --no-build skips the CMake build.
set -euo pipefail
cd "$(dirname "$0")/.."

WITH_TORCH=0
BUILD=1
for arg in "$@"; do
  case "$arg" in
    --torch) WITH_TORCH=1 ;;
    --no-build) BUILD=0 ;;
    *) echo "setup.sh: unknown option '$arg'" >&2; exit 2 ;;
  esac
done

PACKAGES=(build-essential cmake pkg-config libeigen3-dev libhdf5-dev nlohmann-json3-dev libcli11-dev libopenmpi-dev openmpi-bin
          libgtest-dev googletest python3 python3-venv python3-pip python3-dev
          libopenblas-pthread-dev  # GEMMs (CMakeLists.txt: TDDM_OPENBLAS)
          clang libomp-dev libclang-rt-14-dev)  # clang: the sanitizer and fuzzer build (tools/test.sh, tools/fuzz.sh)
missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get install -y --no-install-recommends "${missing[@]}" || { apt-get update && apt-get install -y --no-install-recommends "${missing[@]}"; }
fi

# Python tooling: Debian's /usr/bin/python3 (3.11) in a venv at .venv, so nothing touches the system site.
if [ ! -x .venv/bin/python ]; then
  /usr/bin/python3 -m venv .venv
fi
# onnxruntime and onnx: the ONNX export's runner and its parity test (tools/plan_onnx.py,
# tests/infer/test_onnx.py; docs/deployment.md), small CPU wheels. pybind11 and pytest: the Python
# module built in this tree (python/) and its tests (tests/python).
if ! .venv/bin/python -c "import numpy, h5py, matplotlib, sklearn, tqdm, onnxruntime, onnx, pybind11, pytest" 2>/dev/null; then
  echo "setup: installing Python tooling into .venv"
  .venv/bin/pip install --quiet --disable-pip-version-check numpy h5py matplotlib scikit-learn tqdm onnxruntime onnx pybind11 pytest
fi
if [ "$WITH_TORCH" = 1 ] && ! .venv/bin/python -c "import torch" 2>/dev/null; then
  echo "setup: installing PyTorch into .venv"
  .venv/bin/pip install --quiet --disable-pip-version-check torch
fi

if [ "$BUILD" = 1 ]; then
  cmake -S . -B build -DCMAKE_BUILD_TYPE=Release > build.configure.log 2>&1 || { cat build.configure.log; exit 1; }
  cmake --build build -j"$(nproc)"
fi
