// tddm bench ops|model|plan|planners|data: the drivers live in bench/ (they measure and return rows);
// here each subcommand parses its options and prints the rows as a table or as JSON lines.
#include <algorithm>
#include <cstdio>

#include "autograd/gemm.h"

#include "bench/comm.h"
#include "bench/data.h"
#include "bench/model.h"
#include "bench/ops.h"
#include "bench/peak.h"
#include "bench/plan.h"
#include "bench/planners.h"
#include "cli/cli.h"
#include "nn/config.h"
#include "nn/model.h"
#include "util/dist.h"

namespace tddm::cli {

namespace {

void print_ops(const std::vector<bench::OpRow>& rows, bool json) {
  for (const auto& r : rows)
    if (json)
      std::printf("{\"impl\": \"%s\", \"op\": \"%s\", \"shape\": \"%s\", \"pass\": \"%s\", \"threads\": %d, \"ms\": %.4f, "
                  "\"gflops\": %.2f, \"gemm_gflops\": %.2f, \"ratio\": %.3f, \"peak_fraction\": %.3f}\n",
                  r.impl.c_str(), r.op.c_str(), r.shape.c_str(), r.pass.c_str(), r.threads, r.ms, r.gflops, r.gemm_gflops,
                  r.gflops / r.gemm_gflops, r.gflops / bench::peak_for_threads(r.threads));
  if (json) return;
  std::printf("%s, GEMM backend %s\n%-24s %-10s %-20s %-4s %7s %10s %8s %11s %7s %6s\n", bench::cpu_model().c_str(),
              ag::gemm_backend(), "impl", "op", "shape", "pass", "threads", "ms", "GFLOP/s", "GEMM GF/s", "ratio", "peak");
  for (const auto& r : rows)
    std::printf("%-24.24s %-10s %-20s %-4s %7d %10.4f %8.1f %11.1f %7.2f %6.2f\n", r.impl.c_str(), r.op.c_str(), r.shape.c_str(), r.pass.c_str(),
                r.threads, r.ms, r.gflops, r.gemm_gflops, r.gflops / r.gemm_gflops, r.gflops / bench::peak_for_threads(r.threads));
  std::printf("(linear MxKxN: x [M, K], W [N, K]; bwd counts both GEMMs, 2x the forward FLOPs; GEMM = the backend's\n"
              " plain A B^T of the forward's size; attention's yardstick is its own QK^T and PV GEMMs, plain Eigen;\n"
              " peak = GFLOP/s over the FMA peak measured at that thread count, as tddm bench peak measures it.)\n");
}

void print_peak(const bench::PeakBench& b, bool json) {
  const bench::PeakAssumption& a = b.assumed;
  if (json) {
    for (size_t i = 0; i < b.threads.size(); ++i)
      std::printf("{\"kind\": \"fma_peak\", \"threads\": %d, \"measured_gflops\": %.2f, \"assumed_gflops\": %.2f}\n",
                  b.threads[i], b.measured[i], a.gflops_per_core() * b.threads[i]);
    for (const auto& r : b.gemm)
      std::printf("{\"kind\": \"gemm\", \"backend\": \"%s\", \"shape\": \"%s\", \"threads\": %d, \"gflops\": %.2f}\n",
                  r.backend.c_str(), r.shape.c_str(), r.threads, r.gflops);
    return;
  }
  std::printf("%s, build %s (%d fp32 lanes)\nassumed peak per core: %d lanes x %d FMA units x 2 FLOP x %.3f GHz = %.1f GFLOP/s\n"
              "  (FMA units assumed; clock from %s)\n",
              bench::cpu_model().c_str(), a.isa.c_str(), a.lanes, a.lanes, a.fma_units, a.ghz, a.gflops_per_core(),
              a.clock_source.c_str());
  std::printf("%7s %18s %17s %9s\n", "threads", "measured GFLOP/s", "assumed GFLOP/s", "ratio");
  for (size_t i = 0; i < b.threads.size(); ++i)
    std::printf("%7d %18.1f %17.1f %9.2f\n", b.threads[i], b.measured[i], a.gflops_per_core() * b.threads[i],
                b.measured[i] / (a.gflops_per_core() * b.threads[i]));
  std::printf("\nGEMM at the model's shapes (nt: C = A B^T, a linear's forward; tn: C = A^T B, its weight gradient)\n"
              "ag::gemm: %s\n", ag::gemm_backend());
  std::printf("%-40s %-16s %7s %9s %12s\n", "backend", "MxKxN", "threads", "GFLOP/s", "of measured");
  for (const auto& r : b.gemm) {
    const size_t i = size_t(std::find(b.threads.begin(), b.threads.end(), r.threads) - b.threads.begin());
    std::printf("%-40s %-16s %7d %9.1f %12.2f\n", r.backend.c_str(), r.shape.c_str(), r.threads, r.gflops,
                r.gflops / b.measured[i]);
  }
}

void add_peak(CLI::App& bench_cmd) {
  static std::vector<int> threads{1, 2};
  static bool json = false;
  auto* cmd = bench_cmd.add_subcommand("peak", "the CPU's fp32 FMA peak (measured and assumed) and GEMM at the model's shapes");
  cmd->add_option("--threads", threads, "thread counts to measure")->delimiter(',')->capture_default_str()->check(CLI::Range(1, 64));
  cmd->add_flag("--json", json, "one JSON object per line");
  cmd->callback([] { print_peak(bench::run_peak_bench(threads), json); });
}

void add_ops(CLI::App& bench_cmd) {
  static bool json = false;
  static bool torch = false;
  auto* cmd = bench_cmd.add_subcommand("ops", "GFLOP/s of linear and attention, forward and backward, vs their GEMMs and the FMA peak");
  cmd->add_flag("--json", json, "one JSON object per line");
  cmd->add_flag("--torch", torch, "also PyTorch at the same shapes (tests/reference/bench_ops_ref.py)");
  cmd->callback([] {
    bench::OpsBenchPlan plan = bench::model_shapes();
    plan.torch = torch;
    print_ops(bench::run_ops_bench(plan), json);
  });
}

void print_model(const bench::ModelBenchOptions& o, const bench::ModelBench& m, bool json) {
  if (dist::world().rank != 0) return;  // under mpirun: rank 0 speaks for the job
  if (json) {
    for (const auto& r : m.rows)
      std::printf("{\"config\": \"%s\", \"impl\": \"%s\", \"batch\": %d, \"threads\": %d, \"step_ms\": %.3f, "
                  "\"samples_per_s\": %.1f, \"latency_ms\": %.3f, \"peak_fraction\": %.4f, \"step_gflop\": %.3f}\n",
                  o.config.c_str(), r.impl.c_str(), o.batch, r.threads, r.step_ms, r.samples_per_s, r.latency_ms,
                  r.peak_fraction, m.step_flops * 1e-9);
    return;
  }
  if (!m.profile.empty()) {
    std::printf("%-22s %8s %12s %12s\n", "op (3 steps)", "calls", "forward ms", "backward ms");
    for (const auto& p : m.profile) std::printf("%-22s %8lld %12.1f %12.1f\n", p.op.c_str(), (long long)p.calls, p.forward_ms, p.backward_ms);
  }
  std::printf("model %s (%lld parameters), batch %d, occupancy 20 agents / 3 static / 40 lanes, M = %d anchors, %s\n"
              "training step: %.2f model GFLOP (3x the forward GEMM FLOPs), GEMM backend %s\n",
              o.config.c_str(), (long long)m.parameters, o.batch, m.anchors, bench::cpu_model().c_str(), m.step_flops * 1e-9,
              ag::gemm_backend());
  const bool ranks = dist::world().size > 1;
  std::printf("%-32s %7s %14s %11s %22s %13s%s\n", "implementation", "threads", "train step ms", "samples/s",
              "batch-1 forward ms", "step / peak", ranks ? "   comm ms/step  exchange ms/step" : "");
  for (const auto& r : m.rows) {
    std::printf("%-32s %7d %14.1f %11.1f %22.2f %13.3f", r.impl.c_str(), r.threads, r.step_ms, r.samples_per_s, r.latency_ms,
                r.peak_fraction);
    if (ranks) std::printf(" %15.2f %17.2f", r.comm_ms, r.exchange_ms);
    std::printf("\n");
  }
}

void add_model(CLI::App& bench_cmd) {
  static bench::ModelBenchOptions o;
  static bool json = false;
  auto* cmd = bench_cmd.add_subcommand("model", "training-step time and batch-1 latency of a model config");
  cmd->add_option("--config", o.config, "model config JSON")->required();
  cmd->add_option("--batch", o.batch, "training batch size")->capture_default_str();
  cmd->add_option("--shards", o.shards, "data-parallel shards of a training step (as the trainer)")->capture_default_str();
  cmd->add_option("--threads", o.threads, "thread counts to measure (per rank under mpirun)")->delimiter(',')->capture_default_str();
  cmd->add_flag("--json", json, "one JSON object per line");
  cmd->add_flag("--profile", o.profile, "print time per op kind");
  cmd->add_flag("--load", o.load, "also measure with another process busy on one core");
  cmd->add_flag("--torch", o.torch, "also run the PyTorch reference (tests/reference/bench_ref.py) in the same table");
  cmd->add_option("overrides", o.overrides, "key=value overrides of the config");
  cmd->callback([] { print_model(o, bench::run_model_bench(o), json); });
}

void print_plan(const bench::PlanBench& p, int calls, bool json) {
  for (const auto& r : p.rows)
    if (json)
      std::printf("{\"model\": \"%s\", \"impl\": \"%s\", \"threads\": %d, \"steps\": %d, \"paths\": %d, \"median_ms\": %.3f, "
                  "\"p99_ms\": %.3f, \"loaded\": %s, \"stalls\": %lld, \"encoder_ms\": %.3f, \"first_call_ms\": %.3f}\n",
                  p.what.c_str(), r.impl.c_str(), r.threads, p.steps, p.paths, r.median_ms, r.p99_ms,
                  r.loaded ? "true" : "false", (long long)r.stalls, r.encoder_ms, r.first_call_ms);
  if (json) return;
  std::printf("planning call of %s: %d solver steps, %d CFG path(s), M = %d anchors, batch 1, %d calls, %s\n", p.what.c_str(),
              p.steps, p.paths, p.anchors, calls, bench::cpu_model().c_str());
  const bool split = std::any_of(p.rows.begin(), p.rows.end(), [](const auto& r) { return r.encoder_ms >= 0; });
  std::printf("%-32s %7s %10s %10s %8s", "implementation", "threads", "median ms", "p99 ms", "stalls");
  if (split) std::printf(" %11s %11s", "encoder ms", "1st call ms");
  std::printf("\n");
  for (const auto& r : p.rows) {
    std::printf("%-32s %7d %10.2f %10.2f %8lld", r.impl.c_str(), r.threads, r.median_ms, r.p99_ms, (long long)r.stalls);
    if (split && r.encoder_ms >= 0) std::printf(" %11.2f %11.2f", r.encoder_ms, r.first_call_ms);
    std::printf("\n");
  }
  auto print_profile = [](const char* who, const std::vector<std::pair<std::string, double>>& rows) {
    if (rows.empty()) return;
    double total = 0;
    for (const auto& r : rows) total += r.second;
    std::printf("\n%s, 1 thread: ms per planning call by op (%.2f ms in all)\n", who, total);
    for (const auto& [op, ms] : rows)
      if (ms >= 0.005 * total) std::printf("  %-28s %8.3f  %5.1f %%\n", op.c_str(), ms, 100 * ms / total);
  };
  print_profile("tddm (ours), forward time attributed to the op recorded next", p.profile);
  print_profile("onnxruntime, its profiler's node times by op type", p.onnx_profile);
  if (!p.onnx_options.empty())
    std::printf("(onnxruntime through its Python API, time around session.run only; encoder: scene -> tokens and the\n"
                " decoder's cross-attention keys and values, for both; 1st call: the denoiser on every anchor of both paths;\n"
                " options %s)\n",
                p.onnx_options.c_str());
  if (std::any_of(p.rows.begin(), p.rows.end(), [](const auto& r) { return r.loaded; }))
    std::printf("(one core busy: a forked process spinning beside the calls; stalls: parallel loops that waited for a\n"
                " worker the OS had descheduled, each followed by 50 ms of loops on the calling thread alone)\n");
}

void add_plan(CLI::App& bench_cmd) {
  static bench::PlanBenchOptions o;
  static bool json = false;
  auto* cmd = bench_cmd.add_subcommand("plan", "latency of a planning call (encoder + all solver steps, both paths)");
  cmd->add_option("--model", o.model, "model folder (tddm export)");
  cmd->add_option("--config", o.config, "or a model config JSON, random weights");
  cmd->add_option("--calls", o.calls, "timed calls per thread count")->capture_default_str();
  cmd->add_flag("--json", json, "one JSON object per line");
  cmd->add_flag("--torch", o.torch, "also time the PyTorch reference running the same algorithm");
  cmd->add_flag("--onnx", o.onnx, "also time ONNX Runtime on the model's ONNX graphs (tddm export-onnx), with the encoder / denoiser split");
  cmd->add_flag("--load", o.load, "also measure with another process busy on one core");
  cmd->add_flag("--profile", o.profile, "time per op kind at 1 thread (ours, and ONNX Runtime's with --onnx)");
  cmd->callback([] { print_plan(bench::run_plan_bench(o), o.calls, json); });
}

void print_planners(const bench::PlannersBenchOptions& o, const bench::PlannersBench& b, bool json) {
  std::printf("planning calls in closed loop (NR), first %zu scenarios of %s, %s\n", b.scenarios, o.scenarios.c_str(),
              bench::cpu_model().c_str());
  if (!json) std::printf("%-56s %7s %7s %10s %10s\n", "planner", "threads", "calls", "median ms", "p99 ms");
  for (const auto& r : b.rows)
    if (json)
      std::printf("{\"planner\": \"%s\", \"threads\": %d, \"calls\": %zu, \"median_ms\": %.3f, \"p99_ms\": %.3f}\n",
                  r.planner.c_str(), r.threads, r.calls, r.median_ms, r.p99_ms);
    else
      std::printf("%-56s %7d %7zu %10.2f %10.2f\n", r.planner.c_str(), r.threads, r.calls, r.median_ms, r.p99_ms);
}

void add_planners(CLI::App& bench_cmd) {
  static bench::PlannersBenchOptions o;
  static bool json = false;
  auto* cmd = bench_cmd.add_subcommand("planners", "closed-loop latency of Planner::plan per planner (median, p99)");
  cmd->add_option("--scenarios", o.scenarios, "scenario file (tddm generate / tddm split)")->required();
  cmd->add_option("--model", o.model, "model folder for the learnt planners");
  cmd->add_option("--planners", o.planners, "planners, repeatable: NAME or NAME:KEY=VALUE;KEY=VALUE")->capture_default_str();
  cmd->add_option("--count", o.count, "scenarios simulated per planner")->capture_default_str();
  cmd->add_option("--threads", o.threads, "thread counts to measure (each planner at each)")
      ->delimiter(',')
      ->capture_default_str()
      ->check(CLI::Range(1, 64));
  cmd->add_flag("--json", json, "one JSON object per line");
  cmd->callback([] { print_planners(o, bench::run_planners_bench(o), json); });
}

void print_data(const bench::DataBenchOptions& o, const bench::DataBench& d) {
  std::printf("%s\n", bench::cpu_model().c_str());
  std::printf("build_scene        %8.1f us/call  (map of %zu lanes, %d agents)\n", d.build_scene.us_per_call,
              d.build_scene.lanes, d.build_scene.agents);
  const auto& io = d.scenario_io;
  std::printf("scenario write     %8.2f ms/scenario (10,000 in %.0f s; %.0f KB each)\n", io.write_ms, io.write_ms * 10,
              io.kb_each);
  std::printf("scenario read      %8.2f ms/scenario (one of %d, random access)\n", io.read_ms, io.written);
  std::printf("loader on %s: %lld samples, chunks of %lld, batch %d%s\n", d.loaded.c_str(), (long long)d.samples,
              (long long)d.chunk_samples, o.batch, o.augment ? ", augmentation on" : "");
  for (const auto& r : d.loader)
    std::printf("loader %-4s %d worker%s %8.0f samples/s  (decode %.2f ms/sample, %2.0f%% of it inside HDF5's lock: "
                "2 workers gain at most %.2fx)\n",
                r.mode.c_str(), r.workers, r.workers == 1 ? " " : "s", r.samples_per_s, r.decode_ms_per_sample,
                100 * r.in_hdf5, r.max_gain(2));
}

void add_data(CLI::App& bench_cmd) {
  static bench::DataBenchOptions o;
  auto* cmd = bench_cmd.add_subcommand("data", "build_scene, scenario file I/O and loader samples/s");
  cmd->add_option("--data", o.data, "scene-tensor file to load (default: a temporary one from grid scenarios)");
  cmd->add_option("--workers", o.workers, "loader worker counts to measure")->delimiter(',');
  cmd->add_option("--modes", o.modes, "chunk decoding: raw (ours, outside HDF5's lock), hdf5")->delimiter(',');
  cmd->add_option("--batch", o.batch, "batch size");
  cmd->add_option("--batches", o.batches, "batches timed per measurement");
  cmd->add_option("--scenarios", o.scenarios, "grid scenarios in the temporary dataset");
  cmd->add_flag("--augment", o.augment, "with state perturbation");
  cmd->callback([] { print_data(o, bench::run_data_bench(o)); });
}

void print_comm(const bench::CommBench& b) {
  if (dist::world().rank != 0) return;
  std::printf("ordered gradient sum (dist::ordered_shard_sum), %d ranks, %s; %s\n", b.ranks, b.transport.c_str(),
              bench::cpu_model().c_str());
  std::printf("measured apart: latency %.2f us, %.2f GB/s point to point at 16 MB (ping-pong), memory %.2f GB/s at 64 MB "
              "(memcpy)\n",
              b.latency_s * 1e6, b.large_bandwidth_gb_per_s, b.dram_gb_per_s);
  std::printf("model per row: K-1 pairwise exchanges (both ranks sending at once) of each collective's size + the "
              "memory passes at the speed of a cold memcpy (out of cache) of that working set\n");
  std::printf("%12s %16s %13s %10s %8s %12s %12s %10s\n", "floats", "wire bytes/rank", "measured ms", "model ms", "ratio",
              "a2a xchg ms", "gather xchg", "mem GB/s");
  for (const auto& r : b.rows)
    std::printf("%12lld %16.0f %13.3f %10.3f %8.2f %12.3f %12.3f %10.2f\n", (long long)r.floats, r.bytes_per_rank, r.measured_ms,
                r.model_ms, r.model_ms > 0 ? r.measured_ms / r.model_ms : 0.0, r.exchange_a2a_ms, r.exchange_ag_ms,
                r.memory_gb_per_s);
  if (b.cluster.empty()) return;
  std::printf("\npredicted: the paper model, batch 320, 500 epochs of 200 k scenarios (TDDM-spec), one shard per rank\n");
  std::printf("%6s %8s %9s %10s %12s %10s %14s\n", "ranks", "Gbit/s", "alpha us", "comm ms", "compute ms", "step ms",
              "days (500 ep)");
  for (const auto& r : b.cluster)
    std::printf("%6d %8.0f %9.1f %10.2f %12.1f %10.1f %14.2f\n", r.ranks, r.gbit_per_s, r.alpha_us, r.comm_ms, r.compute_ms,
                r.step_ms, r.days_500_epochs);
}

void add_comm(CLI::App& bench_cmd) {
  static bench::CommBenchOptions o;
  static std::string paper_config;
  auto* cmd = bench_cmd.add_subcommand("comm", "under mpirun: the gradient exchange against message size, and its cost model");
  cmd->add_option("--floats", o.floats, "message sizes in floats (default 2^10 ... 2^23)")->delimiter(',');
  cmd->add_option("--shards-per-rank", o.shards_per_rank, "shards each rank holds")->capture_default_str();
  cmd->add_option("--reps", o.reps, "timed repetitions per size (median)")->capture_default_str();
  cmd->add_option("--paper-config", paper_config, "model config whose parameter count the cluster prediction uses");
  cmd->add_option("--paper-samples-per-s", o.paper_samples_per_s,
                  "one rank's training samples/s of that model (tddm bench model), for the prediction");
  cmd->callback([] {
    if (!paper_config.empty()) o.paper_parameters = nn::TddmModel(nn::load_model_config(paper_config, {})).counts().total;
    print_comm(bench::run_comm_bench(o));
  });
}

}  // namespace

void add_bench_command(CLI::App& app) {
  auto* bench_cmd = app.add_subcommand("bench", "benchmarks: figures printed, never asserted");
  bench_cmd->require_subcommand(1);
  add_peak(*bench_cmd);
  add_ops(*bench_cmd);
  add_model(*bench_cmd);
  add_plan(*bench_cmd);
  add_planners(*bench_cmd);
  add_data(*bench_cmd);
  add_comm(*bench_cmd);
}

}  // namespace tddm::cli
