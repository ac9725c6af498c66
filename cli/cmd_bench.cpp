#include "cli/cli.h"

namespace tddm::cli {

void run_ops_bench(bool json);  // bench_ops.cpp

void add_bench_command(CLI::App& app) {
  auto* bench = app.add_subcommand("bench", "benchmarks: figures printed, never asserted");
  bench->require_subcommand(1);

  auto* ops = bench->add_subcommand("ops", "GFLOP/s of linear and attention, forward and backward, vs plain Eigen GEMM");
  static bool ops_json = false;
  ops->add_flag("--json", ops_json, "one JSON object per line");
  ops->callback([] { run_ops_bench(ops_json); });

  add_bench_data(*bench);
  add_bench_model(*bench);
  add_bench_plan(*bench);
  add_bench_planners(*bench);
}

}  // namespace tddm::cli
