// tddm bench peak: the yardstick for every other figure. The CPU's fp32 FMA peak, measured with
// register-resident FMA chains (1 and all threads) beside the peak assumed from its vector width,
// FMA units and clock; and the GEMM backends at the model's shapes as a fraction of it.
#pragma once
#include <string>
#include <vector>

#include "bench/ops.h"

namespace tddm::bench {

// What the theoretical peak assumes: lanes x FMA units x 2 FLOPs x clock, per core.
struct PeakAssumption {
  std::string isa;           // "AVX-512" | "AVX2 + FMA" | "scalar"
  int lanes = 1;             // fp32 lanes of the widest vector the build uses (-march=native)
  int fma_units = 2;         // assumed: two FMA pipes (Intel since Haswell, AMD since Zen 2)
  double ghz = 0;            // the clock below
  std::string clock_source;  // cpufreq's maximum, else /proc/cpuinfo's current "cpu MHz"
  double gflops_per_core() const { return double(lanes) * fma_units * 2.0 * ghz; }
};
PeakAssumption assumed_peak();

// GFLOP/s of `threads` threads each running independent FMA chains for about `seconds`.
double measured_peak_gflops(int threads, double seconds = 0.25);

// Measured peak per thread count (0.2 s, best of five), measured once per count and remembered:
// bench ops and bench model divide by it and measure it before anything else.
double peak_for_threads(int threads);

struct GemmRow {
  std::string backend, shape;  // "eigen" | "ag::gemm" (the build's backend, ag::gemm_backend()); "MxKxN nt" (C = A B^T) or "tn" (C = A^T B)
  int threads;
  double gflops;
};

struct PeakBench {
  PeakAssumption assumed;
  std::vector<int> threads;
  std::vector<double> measured;  // per thread count
  std::vector<GemmRow> gemm;
};

PeakBench run_peak_bench(const std::vector<int>& threads, const TimingOptions& timing = {});

}  // namespace tddm::bench
