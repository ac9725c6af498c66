// tddm bench model: training-step time (the trainer's data-parallel step: forward, TDDM's loss,
// backward) and samples/s, and batch-1 forward latency, at a realistic occupancy (20 agents,
// 40 lanes, 3 static objects), per thread count; optionally the PyTorch reference
// (tests/reference/bench_ref.py) on the same config and batch.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "bench/timing.h"

namespace tddm::bench {

struct ModelBenchOptions {
  std::string config;                   // model config JSON
  std::vector<std::string> overrides;   // key=value on it
  int batch = 32;
  int shards = 2;                       // data-parallel shards of a step, as the trainer's `shards`
  std::vector<int> threads{1, 2};
  bool torch = false;                   // also the PyTorch reference's rows
  bool profile = false;                 // time per op kind (1 thread, 1 shard, 3 steps)
  bool load = false;                    // also every thread count again with another process busy on one core
  TimingOptions step_timing{5, 0.2}, latency_timing{7, 0.1};
};

struct ModelRow {
  std::string impl;  // "tddm (ours)" (", one core busy" under --load) or "torch VERSION"
  int threads;
  double step_ms, samples_per_s, latency_ms;
  double comm_ms = 0;  // per step in collectives (under mpirun; waiting for the slowest rank included)
  double peak_fraction = 0;  // model FLOPs per second over the measured FMA peak at `threads` (bench/peak.h)
  double exchange_ms = 0;    // of comm_ms, the gradient exchange itself (the rest: waiting for the slowest rank)
};

struct OpProfileRow {
  std::string op;
  int64_t calls;
  double forward_ms, backward_ms;  // forward time is attributed to the op recorded next
};

struct ModelBench {
  int64_t parameters = 0;
  int anchors = 0;
  // Model FLOPs of one training step: 3x the forward FLOPs of the GEMM-bound ops the tapes count
  // (linear, matmul, attention; a backward pass is twice its forward), nothing for elementwise ops.
  double step_flops = 0;
  std::vector<ModelRow> rows;
  std::vector<OpProfileRow> profile;  // slowest first; empty unless asked for
};

ModelBench run_model_bench(const ModelBenchOptions& o);

}  // namespace tddm::bench
