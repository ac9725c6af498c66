// tddm bench plan: latency of one planning call (encoder + every solver step, both CFG paths) at
// batch 1, per thread count: median and p99. A model folder, or a model config with random weights;
// optionally the PyTorch reference (tests/reference/bench_plan_ref.py) running the same algorithm, and
// ONNX Runtime on the graphs of `tddm export-onnx` (tests/reference/bench_onnx_ref.py, docs/deployment.md).
#pragma once
#include <string>
#include <vector>

namespace tddm::bench {

struct PlanBenchOptions {
  std::string model;   // a model folder (tddm export), or
  std::string config;  // a model config JSON with random weights
  int calls = 50;      // timed calls per thread count
  std::vector<int> threads{1, 2};
  bool torch = false;
  bool onnx = false;   // also ONNX Runtime on the model's exported graphs (tests/reference/bench_onnx_ref.py)
  bool load = false;   // also every thread count again with another process busy on one core
  bool profile = false;  // time per op kind, 1 thread (ours; ONNX Runtime's with onnx)
};

struct PlanRow {
  std::string impl;
  int threads;
  double median_ms, p99_ms;
  bool loaded = false;    // measured with another process busy on one core
  int64_t stalls = 0;     // parallel loops that waited for a descheduled worker (util/loop_pool.h)
  // The split (medians; < 0: not measured): the encoder (with the cross-attention keys and values
  // where the runtime computes them once) and the first denoiser call (M anchors on each path).
  double encoder_ms = -1, first_call_ms = -1;
};

struct PlanBench {
  std::string what;  // the model folder or config timed
  int steps = 0, paths = 0, anchors = 0;
  std::vector<PlanRow> rows;
  std::string onnx_options;  // how ONNX Runtime was configured (--onnx)
  // --profile: ms per planning call by op kind (ours) and by ONNX op type (ONNX Runtime), slowest first.
  std::vector<std::pair<std::string, double>> profile, onnx_profile;
};

PlanBench run_plan_bench(const PlanBenchOptions& o);

}  // namespace tddm::bench
