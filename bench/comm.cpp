#include "bench/comm.h"

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <cstring>

#include "bench/timing.h"
#include "util/dist.h"
#include "util/error.h"

namespace tddm::bench {

double CommModel::memory_bytes(int K, int L, int64_t n) {
  const double bytes = 4.0 * double(n);
  const double pack = L == 1 ? 0.0 : 2 * bytes * double(L), sum = bytes * double(L * K) / double(K) + bytes / double(K);
  const double own_blocks = 2 * (bytes * double(L) / double(K) + bytes / double(K));  // each collective's self-copy
  return pack + sum + own_blocks;
}

double CommModel::seconds(int K, int L, int64_t n, double a2a_message_s, double ag_message_s, double memory_s_per_byte) {
  return double(K - 1) * (a2a_message_s + ag_message_s) + memory_bytes(K, L, n) * memory_s_per_byte;
}

double CommModel::network_seconds(int K, int L, int64_t n, double memory_s_per_byte) const {
  return seconds(K, L, n, alpha_s + message_bytes_all_to_all(K, L, n) * beta_s_per_byte,
                 alpha_s + message_bytes_all_gather(K, n) * beta_s_per_byte, memory_s_per_byte);
}

namespace {

using Clock = std::chrono::steady_clock;

// Seconds per byte of a memcpy of `bytes` on this rank (read + write counted as 2 bytes per byte
// copied), cold: the copies rotate through a pool of at least 256 MB, far above the last-level
// cache, so neither side was touched recently. That is how the exchange's passes meet a step's
// gradients (written by the backward pass long before) and MPI's shared-memory segments (written by
// the other process); a copy repeated on the same two buffers ran in cache and made the model 1.6-3.2x
// low at 256 k-4 M floats.
double memory_seconds_per_byte(size_t bytes) {
  bytes = std::max<size_t>(bytes, 4096);
  const size_t slots = std::max<size_t>(4, (size_t(256) << 20) / bytes);
  std::vector<char> pool(slots * bytes, 1);  // every page mapped before the timing
  const int reps = int(std::clamp<size_t>((size_t(256) << 20) / bytes, 5, 2001));
  std::vector<double> t;
  for (int r = 0; r < reps; ++r) {
    char* src = pool.data() + (size_t(2 * r) % slots) * bytes;
    char* dst = pool.data() + (size_t(2 * r + 1) % slots) * bytes;
    const auto t0 = Clock::now();
    std::memcpy(dst, src, bytes);
    t.push_back(std::chrono::duration<double>(Clock::now() - t0).count());
  }
  double s = percentile(t, 50) / (2.0 * double(bytes));
  dist::broadcast(&s, sizeof s, 0);
  return s;
}

// The paper's schedule (TDDM-spec: 500 epochs of 200 k scenarios, batch 320) on K ranks.
ClusterRow cluster_row(int K, double gbit, double alpha_us, double dram_s_per_byte, const CommBenchOptions& o) {
  CommModel net;
  net.alpha_s = alpha_us * 1e-6;
  net.beta_s_per_byte = 8.0 / (gbit * 1e9);
  ClusterRow r{K, gbit, alpha_us, 0, 0, 0, 0};
  r.comm_ms = net.network_seconds(K, 1, o.paper_parameters, dram_s_per_byte) * 1e3;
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
  // The summary constants, measured apart from the operation the model predicts.
  out.latency_s = dist::pingpong_seconds(8, 201);
  out.large_bandwidth_gb_per_s = 1e-9 * double(size_t(16) << 20) / dist::pingpong_seconds(size_t(16) << 20, 9);
  const double dram_s_per_byte = memory_seconds_per_byte(size_t(64) << 20);
  out.dram_gb_per_s = 1e-9 / dram_s_per_byte;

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
    // This row's constants: one message of each collective's size, and a copy of the exchange's working set.
    const double a2a = dist::exchange_seconds(size_t(CommModel::message_bytes_all_to_all(g.size, L, n)), o.reps);
    const double ag = dist::exchange_seconds(size_t(CommModel::message_bytes_all_gather(g.size, n)), o.reps);
    const double mem = memory_seconds_per_byte(size_t(CommModel::message_bytes_all_gather(g.size, n)));
    CommRow row{n, 4.0 * double(n) * double(g.size - 1) / double(g.size) * double(L + 1), measured * 1e3,
                CommModel::seconds(g.size, L, n, a2a, ag, mem) * 1e3};
    row.exchange_a2a_ms = a2a * 1e3, row.exchange_ag_ms = ag * 1e3, row.memory_gb_per_s = 1e-9 / mem;
    out.rows.push_back(row);
  }
  if (o.paper_parameters > 0 && o.paper_samples_per_s > 0)
    for (double gbit : {10.0, 100.0})
      for (int K : {8, 32, 128}) out.cluster.push_back(cluster_row(K, gbit, gbit >= 100 ? 5.0 : 25.0, dram_s_per_byte, o));
  return out;
}

}  // namespace tddm::bench
