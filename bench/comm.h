// tddm bench comm (under mpirun): the gradient exchange of a distributed training step
// (dist::ordered_shard_sum) against message size, beside an analytic model built from independently
// measured latency and bandwidth (ping-pong) and memory bandwidth; and the model's prediction for
// a cluster training the paper model.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

namespace tddm::bench {

// The cost model of dist::ordered_shard_sum for K ranks holding L shards each of n floats: an
// all-to-all and an all-gather, each K - 1 messages (latency alpha s) carrying 4 n (K-1)/K (L + 1)
// bytes per rank in all (beta s per byte), plus packing L n floats and summing S n / K of them
// (gamma s per byte of memory traffic).
struct CommModel {
  double alpha_s = 0, beta_s_per_byte = 0, gamma_s_per_byte = 0;
  double seconds(int K, int L, int64_t n) const;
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
};

struct ClusterRow {
  int ranks;
  double gbit_per_s, alpha_us, comm_ms, compute_ms, step_ms, days_500_epochs;
};

struct CommBench {
  int ranks = 1;
  std::string transport;
  CommModel model;
  std::vector<CommRow> rows;
  std::vector<ClusterRow> cluster;
};

CommBench run_comm_bench(const CommBenchOptions& o);

}  // namespace tddm::bench
