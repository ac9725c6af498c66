// One training step, data-parallel: the batch is split into a fixed number of shards (micro-batches);
// each shard runs forward and backward on its own tape with single-threaded kernels, into its own
// gradient buffer; the buffers are summed in shard order. One synchronization per step instead of one
// per op (robust when the cores are shared), and the same bits whatever the thread count, since the
// shards, not the threads, fix the arithmetic.
#pragma once
#include <string>
#include <utility>
#include <vector>

#include "train/objective.h"

namespace tddm::train {

struct StepResult {
  double loss = 0, l1 = 0, continuity = 0, bce = 0, accuracy = 0;
  std::string non_finite;  // "" or what was not finite ("loss", "gradient of 'name'")
};

// Samples [begin, end) of a batch as a batch of their own.
data::SceneBatch slice_batch(const data::SceneBatch& b, int begin, int end);

// Under MPI (util/dist.h) each of the K ranks runs shards [rank S / K, (rank + 1) S / K) on its part of
// the batch, and the shard gradients are summed in shard order across ranks: K ranks give the bits of
// one process with the same shard count.
class ShardedStep {
 public:
  ShardedStep(nn::TddmModel& model, const Objective& objective, int shards);
  // Forward + backward of the batch at this step (noise and dropout from (seed, step, shard)); leaves
  // the mean gradient over the batch in the store's gradient buffer. `part` holds this rank's samples
  // of a batch of `batch_size` (rank_part(batch_size)); one process: the whole batch.
  StepResult run(const data::SceneBatch& part, int batch_size, uint64_t seed, int64_t step);
  StepResult run(const data::SceneBatch& batch, uint64_t seed, int64_t step) { return run(batch, batch.size, seed, step); }
  int shards() const { return shards_; }
  // Forward FLOPs of the GEMM-bound ops in this rank's shards at the last run() (the tapes' counters).
  double forward_flops() const;
  // Batch positions [first, last) of this rank's shards in a batch of batch_size samples.
  std::pair<int, int> rank_part(int batch_size) const;
  // Seconds of the last run() inside the gradient exchange (under MPI): the communication itself,
  // without the wait for the slowest rank's compute, which the loss gather before it absorbs.
  double exchange_seconds() const { return exchange_s_; }

 private:
  nn::TddmModel& model_;
  const Objective& objective_;
  int shards_, first_shard_;
  std::vector<std::unique_ptr<ag::Tape<float>>> tapes_;  // this rank's shards
  std::vector<std::vector<float>> grads_;
  double exchange_s_ = 0;
};

}  // namespace tddm::train
