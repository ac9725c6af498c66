// The reference scripts (tests/reference/*.py: PyTorch, ONNX Runtime) run beside our figures (bench --torch, --onnx).
#pragma once
#include <string>
#include <vector>

#include "util/config.h"

namespace tddm::bench {

// The interpreter and script that run `script`: the script from $TDDM_REFERENCE_DIR (default
// tests/reference, relative to the working directory), the interpreter from $TDDM_PYTHON (default
// .venv/bin/python, else python3 on the PATH). No source path is compiled into the binary. An error
// names the script when it is not there.
std::vector<std::string> reference_argv(const std::string& script);

// Runs the script with `args` and "--out FILE" (a fresh file in the temporary directory) as an argv
// vector, never through a shell, so paths with spaces or `;` are passed as they are; returns FILE's
// JSON. An error names `what` and says what to install when the script fails (`needs`: PyTorch by
// default).
json run_reference(const std::string& script, const std::vector<std::string>& args, const std::string& what,
                   const std::string& needs = "torch installed? tools/setup.sh --torch");

}  // namespace tddm::bench
