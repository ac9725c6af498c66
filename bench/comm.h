// tddm bench comm (under mpirun): the gradient exchange of a distributed training step
// (dist::ordered_shard_sum) against message size, beside an analytic model built from independently
// pairwise exchanges (both ranks sending at once) and memory copies measured at the sizes it uses; and
// the model's prediction for a cluster training the paper model.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

namespace tddm::bench {

// The cost model of dist::ordered_shard_sum for K ranks holding L shards each of n floats, composed
// of pairwise exchanges and memory traffic: an all-to-all of K - 1 exchanges of 4 L n / K bytes each
// way, an all-gather of K - 1 exchanges of 4 n / K bytes, and the memory passes around them (packing
// L n floats, unless L = 1, whose shard is sent in place; each collective's copy of the rank's own block; summing S n / K floats). One exchange
// of m bytes costs, on this machine, a simultaneous send and receive of that size measured apart
// (dist::exchange_seconds); on a full-duplex network alpha + m beta. Memory passes run at the speed of
// a cold memcpy of one slice (4 n / K bytes, the size of the copies the collectives make of a rank's
// own block): source and destination out of cache, as a step's gradients and MPI's segments are.
struct CommModel {
  double alpha_s = 0, beta_s_per_byte = 0;  // a network's (the cluster prediction)
  // With the two exchanges' times given (a2a: one all-to-all exchange, ag: one all-gather exchange).
  static double seconds(int K, int L, int64_t n, double a2a_message_s, double ag_message_s, double memory_s_per_byte);
  double network_seconds(int K, int L, int64_t n, double memory_s_per_byte) const;
  static double memory_bytes(int K, int L, int64_t n);
  static double message_bytes_all_to_all(int K, int L, int64_t n) { return 4.0 * double(n) * double(L) / double(K); }
  static double message_bytes_all_gather(int K, int64_t n) { return 4.0 * double(n) / double(K); }
};

struct CommBenchOptions {
  std::vector<int64_t> floats;  // message sizes (empty: 2^10 ... 2^23)
  int shards_per_rank = 1;
  int reps = 9;
  int64_t paper_parameters = 0;   // for the cluster prediction (0: skip it)
  double paper_samples_per_s = 0;  // one rank's training speed of the paper model (samples/s)
};

struct CommRow {
  int64_t floats;
  double bytes_per_rank, measured_ms, model_ms;
  // The constants of this row's model, measured apart at its own sizes.
  double exchange_a2a_ms = 0, exchange_ag_ms = 0, memory_gb_per_s = 0;
};

struct ClusterRow {
  int ranks;
  double gbit_per_s, alpha_us, comm_ms, compute_ms, step_ms, days_500_epochs;
};

struct CommBench {
  int ranks = 1;
  std::string transport;
  double latency_s = 0, large_bandwidth_gb_per_s = 0, dram_gb_per_s = 0;  // the summary constants
  std::vector<CommRow> rows;
  std::vector<ClusterRow> cluster;
};

CommBench run_comm_bench(const CommBenchOptions& o);

}  // namespace tddm::bench
