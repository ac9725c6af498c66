// Timing for benchmarks: warm up, size a batch of calls to a minimum duration, report the median
// batch; percentiles of a sample; the CPU's name (timings are only comparable on one CPU).
#pragma once
#include <algorithm>
#include <string>
#include <vector>

#include "util/threads.h"

namespace tddm::bench {

// How a figure is timed: `batches` timed batches of as many calls as last at least `batch_seconds`.
struct TimingOptions {
  int batches = 7;
  double batch_seconds = 0.025;
};

// Median seconds per call of fn (one warm-up call first: caches, lazy allocations).
template <class F>
double median_seconds(F&& fn, TimingOptions o = {}) {
  fn();
  int iters = 1;
  for (;;) {
    Timer t;
    for (int i = 0; i < iters; ++i) fn();
    if (t.seconds() >= o.batch_seconds || iters >= (1 << 20)) break;
    iters *= 2;
  }
  std::vector<double> per_call;
  for (int b = 0; b < std::max(1, o.batches); ++b) {
    Timer t;
    for (int i = 0; i < iters; ++i) fn();
    per_call.push_back(t.seconds() / iters);
  }
  std::sort(per_call.begin(), per_call.end());
  return per_call[per_call.size() / 2];
}

// Percentile p (0..100) of a sample, linear between order statistics; 0 for an empty sample.
inline double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const double pos = std::clamp(p, 0.0, 100.0) / 100.0 * double(v.size() - 1);
  const size_t lo = size_t(pos), hi = std::min(v.size() - 1, lo + 1);
  return v[lo] + (v[hi] - v[lo]) * (pos - double(lo));
}

// "model name" of /proc/cpuinfo, or "unknown CPU".
std::string cpu_model();

// Another process busy on one core for this object's lifetime (a forked child spinning until it is
// killed): how a planner embedded in a driving stack finds its cores. `--load` of bench plan/model.
class BusyCore {
 public:
  BusyCore();
  ~BusyCore();
  BusyCore(const BusyCore&) = delete;
  BusyCore& operator=(const BusyCore&) = delete;

 private:
  int pid_ = -1;
};

}  // namespace tddm::bench
