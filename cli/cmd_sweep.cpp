// tddm sweep: the command line of sweep/sweep.h.
#include <cstdio>

#include "cli/cli.h"
#include "sweep/sweep.h"
#include "util/dist.h"
#include "util/error.h"

namespace tddm::cli {

namespace {

struct SweepArgs {
  sweep::SweepOptions o;
  std::vector<std::string> grids, presets, eval, modes = {"nr"};
  bool quiet = false;
};

void run_sweep_command(SweepArgs& a) {
  for (const auto& g : a.grids) a.o.grids.push_back(sweep::parse_grid(g));
  a.o.presets = a.presets;
  a.o.eval = a.eval;
  a.o.modes = a.modes;
  a.o.progress = !a.quiet;
  const int appended = sweep::run_sweep(a.o);
  if (!a.o.dry_run && dist::world().rank == 0) std::printf("sweep: %d ledger lines appended; %s/results.md\n", appended, a.o.out.c_str());
}

}  // namespace

void add_sweep_commands(CLI::App& app) {
  static SweepArgs a;
  auto* cmd = app.add_subcommand("sweep", "train and evaluate a grid of configs x seeds, resumable (docs/sweeps.md)");
  cmd->add_option("--config", a.o.base_config, "base training config (cells lay their grid values over it)");
  cmd->add_option("--grid", a.grids, "KEY=V1,V2,... (repeatable; cells are the product; inference.* keys share trainings)");
  cmd->add_option("--preset", a.presets, "config files, each a cell (instead of --config; grids apply to each)")->delimiter(',');
  cmd->add_option("--seeds", a.o.seeds, "training seeds per cell (the config's seed, seed + 1, ...)");
  cmd->add_option("--eval", a.eval, "split names (built in --splits-dir) or scenario files")->delimiter(',')->required();
  cmd->add_option("--splits-dir", a.o.splits_dir, "where split names resolve: DIR/NAME/scenarios.h5");
  cmd->add_option("--modes", a.modes, "nr, r")->delimiter(',');
  cmd->add_option("--out", a.o.out, "sweep folder (ledger.jsonl, results.md, plot.svg, runs/, evals/)")->required();
  cmd->add_option("--baseline", a.o.baseline, "cell name for paired differences (default: the first cell)");
  cmd->add_option("--jobs", a.o.jobs, "simulation workers (0 = all cores)");
  cmd->add_option("--threads", a.o.threads, "training threads (0 = the config's; never changes the numbers)");
  cmd->add_option("--cell", a.o.only_cell, "run only cell K (0-based; one cell per cluster job)");
  cmd->add_flag("--dry-run", a.o.dry_run, "list the cells and the projected hours, run nothing");
  cmd->add_flag("--quiet", a.quiet, "no progress bars");
  cmd->callback([] { run_sweep_command(a); });
}

}  // namespace tddm::cli
