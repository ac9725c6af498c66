#include "bench/peak.h"

#include <immintrin.h>
#include <omp.h>

#include <cmath>
#include <fstream>
#include <map>
#include <mutex>

#include "autograd/gemm.h"
#include "autograd/kernels.h"
#include "util/error.h"
#include "util/rng.h"
#include "util/threads.h"

namespace tddm::bench {

namespace {

// Independent accumulators: enough FMAs in flight to cover the FMA latency (4-5 cycles) on two
// pipes, few enough to stay in registers (16 vector registers with AVX2).
constexpr int kChains = 12;

#if defined(__AVX512F__)
constexpr int kLanes = 16;
const char* const kIsa = "AVX-512";
#elif defined(__AVX2__) && defined(__FMA__)
constexpr int kLanes = 8;
const char* const kIsa = "AVX2 + FMA";
#else
constexpr int kLanes = 1;
const char* const kIsa = "scalar";
#endif

// iters x kChains dependent FMAs per chain; returns a value the compiler cannot drop. noipa: the
// function is pure, and without it GCC may reuse one call's result for the next call with the same
// count (it did with AVX-512: the sizing run then took no time and the timed run ran for an hour).
__attribute__((noipa)) float fma_chains(int64_t iters) {
#if defined(__AVX512F__)
  __m512 acc[kChains];
  const __m512 a = _mm512_set1_ps(0.999999f), b = _mm512_set1_ps(1e-7f);
  for (int c = 0; c < kChains; ++c) acc[c] = _mm512_set1_ps(float(c));
  for (int64_t i = 0; i < iters; ++i)
    for (int c = 0; c < kChains; ++c) acc[c] = _mm512_fmadd_ps(acc[c], a, b);
  __m512 s = acc[0];
  for (int c = 1; c < kChains; ++c) s = _mm512_add_ps(s, acc[c]);
  return _mm512_reduce_add_ps(s);
#elif defined(__AVX2__) && defined(__FMA__)
  __m256 acc[kChains];
  const __m256 a = _mm256_set1_ps(0.999999f), b = _mm256_set1_ps(1e-7f);
  for (int c = 0; c < kChains; ++c) acc[c] = _mm256_set1_ps(float(c));
  for (int64_t i = 0; i < iters; ++i)
    for (int c = 0; c < kChains; ++c) acc[c] = _mm256_fmadd_ps(acc[c], a, b);
  __m256 s = acc[0];
  for (int c = 1; c < kChains; ++c) s = _mm256_add_ps(s, acc[c]);
  alignas(32) float out[8];
  _mm256_store_ps(out, s);
  return out[0] + out[7];
#else
  float acc[kChains];
  for (int c = 0; c < kChains; ++c) acc[c] = float(c);
  for (int64_t i = 0; i < iters; ++i)
    for (int c = 0; c < kChains; ++c) acc[c] = std::fma(acc[c], 0.999999f, 1e-7f);
  float s = 0;
  for (float v : acc) s += v;
  return s;
#endif
}

double flops_of(int64_t iters) { return double(iters) * kChains * kLanes * 2.0; }

// The first number on a line of `path` starting with `key` (a cpuinfo field), or 0.
double cpuinfo_mhz() {
  std::ifstream in("/proc/cpuinfo");
  for (std::string line; std::getline(in, line);)
    if (line.rfind("cpu MHz", 0) == 0) {
      const auto colon = line.find(':');
      if (colon != std::string::npos) return std::atof(line.c_str() + colon + 1);
    }
  return 0;
}

double cpufreq_max_khz() {
  std::ifstream in("/sys/devices/system/cpu/cpu0/cpufreq/cpuinfo_max_freq");
  double khz = 0;
  return in >> khz ? khz : 0;
}

void gemm_rows(const std::string& backend, bool eigen, int threads, const TimingOptions& timing, std::vector<GemmRow>& rows) {
  // Forward x W^T at the paper config's linear shapes (bench ops) and the small config's MLP, and
  // weight gradients dY^T x (tn) of both widths.
  struct Form {
    int64_t m, k, n;
    bool tn;
  };
  std::vector<Form> forms;
  for (const LinearShape& s : model_shapes().linear) forms.push_back({s.M, s.K, s.N, false});
  forms.push_back({2240, 96, 384, false});
  forms.push_back({192, 2240, 192, true});
  forms.push_back({96, 2240, 96, true});
  Rng rng(9);
  for (const Form& f : forms) {
    std::vector<float> A(size_t(f.m * f.k)), B(size_t(f.n * f.k)), C(size_t(f.m * f.n));
    for (float& v : A) v = float(rng.uniform(-1, 1));
    for (float& v : B) v = float(rng.uniform(-1, 1));
    const double s = median_seconds(
        [&] {
          if (eigen) ag::gemm_eigen<float>(f.tn, !f.tn, f.m, f.n, f.k, A.data(), B.data(), 0.0f, C.data());
          else ag::gemm<float>(f.tn, !f.tn, f.m, f.n, f.k, A.data(), B.data(), 0.0f, C.data());
        },
        timing);
    rows.push_back({backend, cat(f.m, "x", f.k, "x", f.n, f.tn ? " tn" : " nt"), threads, 2.0 * f.m * f.n * f.k / s * 1e-9});
  }
}

}  // namespace

PeakAssumption assumed_peak() {
  PeakAssumption a;
  a.isa = kIsa;
  a.lanes = kLanes;
  if (const double khz = cpufreq_max_khz(); khz > 0) {
    a.ghz = khz * 1e-6;
    a.clock_source = "cpufreq's maximum";
  } else {
    a.ghz = cpuinfo_mhz() * 1e-3;
    a.clock_source = "/proc/cpuinfo's cpu MHz (no cpufreq here: a VM's nominal clock; turbo may exceed it)";
  }
  return a;
}

double measured_peak_gflops(int threads, double seconds) {
  // Size the run on one thread, then run it on every thread at once.
  int64_t iters = 1 << 16;
  double sized_s = 0;
  for (;;) {
    Timer t;
    volatile float probe = fma_chains(iters);  // volatile: the call has no side effect and would be dropped
    (void)probe;
    sized_s = t.seconds();
    if (sized_s >= 0.02) break;
    iters *= 2;
  }
  iters = std::max<int64_t>(1, int64_t(double(iters) * seconds / sized_s));
  double best = 0;
  for (int rep = 0; rep < 5; ++rep) {  // the best of five: the peak is what the cores can do at best
    float sinks[64] = {};
    Timer t;
#pragma omp parallel num_threads(threads)
    sinks[omp_get_thread_num() % 64] = fma_chains(iters);
    const double s = t.seconds();
    volatile float keep = sinks[0];
    (void)keep;
    best = std::max(best, flops_of(iters) * threads / s * 1e-9);
  }
  return best;
}

double peak_for_threads(int threads) {
  static std::mutex m;
  static std::map<int, double> known;
  std::lock_guard<std::mutex> lock(m);
  auto it = known.find(threads);
  if (it == known.end()) it = known.emplace(threads, measured_peak_gflops(threads, 0.2)).first;
  return it->second;
}

PeakBench run_peak_bench(const std::vector<int>& threads, const TimingOptions& timing) {
  PeakBench b;
  b.assumed = assumed_peak();
  b.threads = threads;
  const int restore = num_threads();
  for (int t : threads) {
    b.measured.push_back(measured_peak_gflops(t));
    set_num_threads(t);
    gemm_rows("eigen", true, t, timing, b.gemm);
    gemm_rows("ag::gemm", false, t, timing, b.gemm);  // never the same GEMM twice: ag::gemm has the register tiles
  }
  set_num_threads(restore);
  return b;
}

}  // namespace tddm::bench
