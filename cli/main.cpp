#include <cstdio>
#include <cstdlib>
#include <exception>

#include "infer/hybrid.h"
#include "infer/planner.h"
#include "cli/cli.h"
#include "util/dist.h"
#include "util/error.h"
#include "util/threads.h"

namespace {

// Every --jobs and --threads option of every subcommand, bounded once here (util/threads.h's limit),
// so a command added later cannot forget it.
void bound_thread_options(CLI::App& app) {
  for (CLI::Option* o : app.get_options([](CLI::Option*) { return true; }))
    if (o->check_lname("jobs") || o->check_lname("threads")) o->check(CLI::Range(0, tddm::max_threads()));
  for (CLI::App* sub : app.get_subcommands([](CLI::App*) { return true; })) bound_thread_options(*sub);
}

}  // namespace

// An error under MPI names its rank and ends the whole job (no rank left waiting in a collective).
// The process ends here, without atexit handlers: after a failed write (a full disk) HDF5 keeps the
// file it could not close, and its own clean-up at exit then crashes on it (HDF5 1.10). Everything
// that was to be kept is closed and renamed already; what is abandoned is a temporary.
[[noreturn]] void fail_with(const char* what) {
  std::fprintf(stderr, "tddm: error: %s%s\n", tddm::dist::rank_prefix().c_str(), what);
  if (tddm::dist::world().size > 1) tddm::dist::abort_job(1);
  std::fflush(nullptr);
  std::_Exit(1);
}

int main(int argc, char** argv) {
  tddm::dist::Session mpi(&argc, &argv);  // MPI only when started by a launcher
  CLI::App app{"tddm: the Temporally Decoupled Diffusion Model planner (train, run, evaluate)"};
  app.require_subcommand(1);
  tddm::infer::register_tddm_planner();    // --planner tddm for tddm simulate
  tddm::infer::register_hybrid_planner();  // --planner tddm-hybrid
  app.set_version_flag("--version", "tddm 0.1");
  tddm::cli::add_bench_command(app);
  tddm::cli::add_model_commands(app);
  tddm::cli::add_anchor_commands(app);
  tddm::cli::add_train_commands(app);
  tddm::cli::add_export_commands(app);
  tddm::cli::add_infer_commands(app);
  tddm::cli::add_data_commands(app);
  tddm::cli::add_sim_commands(app);
  tddm::cli::add_metrics_commands(app);
  tddm::cli::add_sweep_commands(app);
  tddm::cli::add_world_commands(app);
  bound_thread_options(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help, --version
    // A bad command line is bad input like any other: one line naming the option, exit 1.
    const auto parsed = app.get_subcommands();  // the subcommand the error belongs to, if any was recognized
    const std::string sub = parsed.empty() ? "" : tddm::cat(parsed.front()->get_name(), " ");
    std::fprintf(stderr, "tddm: error: %s (see tddm %s--help)\n", e.what(), sub.c_str());
    return 1;
  } catch (const std::exception& e) {
    fail_with(e.what());
  }
  return 0;
}
