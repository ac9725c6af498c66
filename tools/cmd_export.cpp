// tddm export: a training run's checkpoint -> the deployable model folder (train/export.h).
#include <cstdio>

#include "tools/cli.h"
#include "train/export.h"

namespace tddm::cli {

void add_export_commands(CLI::App& app) {
  static std::string run, out;
  static int64_t step = 0;
  auto* cmd = app.add_subcommand("export", "write the deployable model folder from a training run's checkpoint");
  cmd->add_option("--checkpoint", run, "training run folder (with checkpoint.h5)")->required();
  cmd->add_option("--out", out, "model folder to write")->required();
  cmd->add_option("--step", step, "a kept checkpoint (checkpoints/step-N.h5, log.keep_every) instead of the latest");
  cmd->callback([] {
    const int64_t exported = train::export_model_folder(run, out, step);
    std::printf("exported step %lld of %s (EMA weights) to %s\n", (long long)exported, run.c_str(), out.c_str());
  });
}

}  // namespace tddm::cli
