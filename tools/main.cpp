#include <cstdio>
#include <exception>

#include "infer/hybrid.h"
#include "infer/planner.h"
#include "tools/cli.h"
#include "util/error.h"

int main(int argc, char** argv) {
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
  tddm::cli::add_world_commands(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const tddm::Error& e) {
    std::fprintf(stderr, "tddm: error: %s\n", e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "tddm: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
