// The PyTorch reference scripts (tests/reference/*.py) run beside our figures (bench --torch).
#pragma once
#include <string>

#include "util/config.h"

namespace tddm::bench {

// The shell command that runs `script` from $TDDM_REFERENCE_DIR (default tests/reference, relative
// to the working directory) with $TDDM_PYTHON (default .venv/bin/python, else python3). No source
// path is compiled into the binary. An error names the script when it is not there.
std::string reference_command(const std::string& script);

// Runs the script with `args` and "--out FILE", and returns FILE's JSON; an error says how to install
// torch when the script fails.
json run_reference(const std::string& script, const std::string& args, const std::string& what);

}  // namespace tddm::bench
