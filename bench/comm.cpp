#include "bench/comm.h"

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <cstring>

#include "bench/timing.h"
#include "util/dist.h"
#include "util/error.h"

namespace tddm::bench {

double CommModel::seconds(int K, int L, int64_t n) const {
  const double bytes = 4.0 * double(n);
  const double wire = bytes * double(K - 1) / double(K) * double(L + 1);
  const double memory = bytes * double(L) * 2 + bytes * double(L * K) / double(K);  // pack (read + write), sum (read)
  return 2.0 * double(K - 1) * alpha_s + wire * beta_s_per_byte + memory * gamma_s_per_byte;
}

namespace {

using Clock = std::chrono::steady_clock;

// Seconds per byte of a large memcpy on this rank (read + write counted as 2 bytes per byte copied).
double memory_seconds_per_byte() {
  std::vector<char> a(size_t(64) << 20, 1), b(a.size());
  std::vector<double> t;
  for (int r = 0; r < 5; ++r) {
    const auto t0 = Clock::now();
    std::memcpy(b.data(), a.data(), a.size());
    t.push_back(std::chrono::duration<double>(Clock::now() - t0).count());
  }
  return percentile(t, 50) / (2.0 * double(a.size()));
}

// The paper's schedule (TDDM-spec: 500 epochs of 200 k scenarios, batch 320) on K ranks.
ClusterRow cluster_row(int K, double gbit, double alpha_us, const CommModel& local, const CommBenchOptions& o) {
  CommModel net = local;
  net.alpha_s = alpha_us * 1e-6;
  net.beta_s_per_byte = 8.0 / (gbit * 1e9);
  ClusterRow r{K, gbit, alpha_us, 0, 0, 0, 0};
  r.comm_ms = net.seconds(K, 1, o.paper_parameters) * 1e3;
  r.compute_ms = 320.0 / double(K) / o.paper_samples_per_s * 1e3;
  r.step_ms = r.comm_ms + r.compute_ms;
  const double steps = 500.0 * 200000.0 / 320.0;
  r.days_500_epochs = steps * r.step_ms * 1e-3 / 86400.0;
  return r;
}

}  // namespace

CommBench run_comm_bench(const CommBenchOptions& o) {
  const dist::Group& g = dist::world();
  TDDM_CHECK(g.size >= 2, "bench comm: run it under mpirun with 2 ranks or more (mpirun -np 2 tddm bench comm)");
  TDDM_CHECK(o.shards_per_rank >= 1 && o.reps >= 1, "bench comm: --shards-per-rank and --reps must be >= 1");
  CommBench out;
  out.ranks = g.size;
  const char* btl = std::getenv("OMPI_MCA_btl");
  out.transport = btl ? cat("OMPI_MCA_btl=", btl) : "Open MPI's default (shared memory within a node)";
  // The model's constants, measured apart from the operation they predict.
  const double small = dist::pingpong_seconds(8, 201), large = dist::pingpong_seconds(size_t(16) << 20, 9);
  out.model.alpha_s = small;
  out.model.beta_s_per_byte = std::max(0.0, large - small) / double(size_t(16) << 20);
  out.model.gamma_s_per_byte = memory_seconds_per_byte();
  dist::broadcast(&out.model.gamma_s_per_byte, sizeof(double), 0);

  std::vector<int64_t> sizes = o.floats;
  if (sizes.empty())
    for (int64_t n = 1 << 10; n <= (int64_t(1) << 23); n *= 4) sizes.push_back(n);
  const int L = o.shards_per_rank, S = L * g.size;
  for (int64_t n : sizes) {
    std::vector<std::vector<float>> shards(size_t(L), std::vector<float>(size_t(n), 1.0f));
    std::vector<const float*> local;
    for (const auto& s : shards) local.push_back(s.data());
    std::vector<float> sum(static_cast<size_t>(n));
    std::vector<double> t;
    for (int r = 0; r < o.reps + 1; ++r) {
      dist::barrier();
      dist::take_comm_seconds();
      dist::ordered_shard_sum(local, g.rank * L, S, n, sum.data());
      if (r > 0) t.push_back(dist::take_comm_seconds());
    }
    double measured = percentile(t, 50);
    dist::broadcast(&measured, sizeof measured, 0);
    out.rows.push_back({n, 4.0 * double(n) * double(g.size - 1) / double(g.size) * double(L + 1), measured * 1e3,
                        out.model.seconds(g.size, L, n) * 1e3});
  }
  if (o.paper_parameters > 0 && o.paper_samples_per_s > 0)
    for (double gbit : {10.0, 100.0})
      for (int K : {8, 32, 128}) out.cluster.push_back(cluster_row(K, gbit, gbit >= 100 ? 5.0 : 25.0, out.model, o));
  return out;
}

}  // namespace tddm::bench
