// Percentile-bootstrap confidence intervals of a mean score: how far a benchmark figure could move
// with another draw of the same number of scenarios. Deterministic: a fixed seed, and the input in
// scenario order (the evaluation assembles results in that order for any job count).
#pragma once
#include <array>
#include <cstdint>
#include <vector>

namespace tddm::sim {

struct BootstrapOptions {
  int resamples = 2000;
  uint64_t seed = 20260;
  double level = 0.95;
};

// [lo, hi] of the mean of `values` (each in the caller's units) over resamples with replacement;
// both equal the value for a single value and are 0 for none.
std::array<double, 2> bootstrap_mean_ci(const std::vector<double>& values, const BootstrapOptions& options = {});

}  // namespace tddm::sim
