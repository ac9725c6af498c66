// Timing for benchmarks: warm up, size a batch of calls to ~25 ms, report the median batch.
#pragma once
#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "util/error.h"
#include "util/threads.h"

namespace tddm::cli {

// The command that runs one of the PyTorch reference scripts (bench --torch): the script from
// $TDDM_REFERENCE_DIR (default tests/reference, from the repository root), the interpreter from
// $TDDM_PYTHON (default .venv/bin/python, else python3). No source path is compiled into the binary.
inline std::string reference_command(const std::string& script) {
  const char* dir = std::getenv("TDDM_REFERENCE_DIR");
  const std::filesystem::path path = std::filesystem::path(dir ? dir : "tests/reference") / script;
  TDDM_CHECK(std::filesystem::exists(path), path.string(),
             ": no such reference script (run from the repository root, or set TDDM_REFERENCE_DIR)");
  const char* py = std::getenv("TDDM_PYTHON");
  const std::string python = py ? py : std::filesystem::exists(".venv/bin/python") ? ".venv/bin/python" : "python3";
  return python + " " + path.string();
}

// Median seconds per call of fn over `batches` timed batches.
template <class F>
double median_seconds(F&& fn, int batches = 7, double batch_seconds = 0.025) {
  fn();  // warm-up: caches, lazy allocations
  int iters = 1;
  for (;;) {
    Timer t;
    for (int i = 0; i < iters; ++i) fn();
    if (t.seconds() >= batch_seconds || iters >= (1 << 20)) break;
    iters *= 2;
  }
  std::vector<double> per_call;
  for (int b = 0; b < batches; ++b) {
    Timer t;
    for (int i = 0; i < iters; ++i) fn();
    per_call.push_back(t.seconds() / iters);
  }
  std::sort(per_call.begin(), per_call.end());
  return per_call[per_call.size() / 2];
}

// Percentile (0..100) of a sample, by sorting a copy.
inline double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const double pos = p / 100.0 * double(v.size() - 1);
  const size_t lo = size_t(pos), hi = std::min(v.size() - 1, lo + 1);
  return v[lo] + (v[hi] - v[lo]) * (pos - double(lo));
}

}  // namespace tddm::cli
