#include "sim/bootstrap.h"

#include <algorithm>
#include <cmath>

#include "util/error.h"
#include "util/rng.h"

namespace tddm::sim {

std::array<double, 2> bootstrap_mean_ci(const std::vector<double>& values, const BootstrapOptions& o) {
  TDDM_CHECK(o.resamples >= 1 && o.level > 0 && o.level < 1, "bootstrap: need resamples >= 1 and 0 < level < 1");
  const size_t n = values.size();
  if (n == 0) return {0.0, 0.0};
  Rng rng(o.seed);
  std::vector<double> means(size_t(o.resamples));
  for (double& m : means) {
    double sum = 0;
    for (size_t i = 0; i < n; ++i) sum += values[rng.below(n)];
    m = sum / double(n);
  }
  std::sort(means.begin(), means.end());
  // Percentiles by the nearest rank on the sorted resample means.
  auto rank = [&](double q) {
    const double r = std::ceil(q * double(means.size())) - 1.0;
    return means[size_t(std::clamp(r, 0.0, double(means.size() - 1)))];
  };
  const double tail = 0.5 * (1.0 - o.level);
  return {rank(tail), rank(1.0 - tail)};
}

}  // namespace tddm::sim
