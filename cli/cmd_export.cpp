// tddm export: a training run's checkpoint -> the deployable model folder (train/export.h);
// tddm export-onnx: the folder's ONNX graphs (infer/onnx_export.h).
#include <cstdio>

#include "cli/cli.h"
#include "infer/onnx_export.h"
#include "train/export.h"
#include "util/error.h"

namespace tddm::cli {

void add_export_commands(CLI::App& app) {
  static std::string run, out;
  static int64_t step = 0;
  static std::string legacy_run;
  static bool onnx = false;
  auto* cmd = app.add_subcommand("export", "write the deployable model folder from a training run's checkpoint");
  cmd->add_option("--run", run, "training run folder (with config.json and checkpoint.h5)");
  cmd->add_option("--checkpoint", legacy_run, "the old name of --run (deprecated)");
  cmd->add_option("--out", out, "model folder to write")->required();
  cmd->add_option("--step", step, "a kept checkpoint (checkpoints/step-N.h5, log.keep_every) instead of the latest");
  cmd->add_flag("--onnx", onnx, "also write encoder.onnx, denoiser.onnx and onnx.json (tddm export-onnx)");
  cmd->callback([] {
    if (!legacy_run.empty()) {
      std::fprintf(stderr, "tddm export: --checkpoint is now --run (it names the run folder)\n");
      TDDM_CHECK(run.empty() || run == legacy_run, "tddm export: give --run once (--checkpoint is its old name)");
      run = legacy_run;
    }
    TDDM_CHECK(!run.empty(), "tddm export: --run RUN_DIR is required (see tddm export --help)");
    const int64_t exported = train::export_model_folder(run, out, step);
    std::printf("exported step %lld of %s (EMA weights) to %s\n", (long long)exported, run.c_str(), out.c_str());
    if (onnx) std::printf("wrote encoder.onnx, denoiser.onnx and onnx.json to %s\n", infer::export_onnx(out).c_str());
  });

  static std::string model, onnx_out;
  auto* ox = app.add_subcommand("export-onnx", "write a model folder's ONNX graphs (encoder.onnx, denoiser.onnx, onnx.json; docs/deployment.md)");
  ox->add_option("model", model, "model folder (tddm export)")->required();
  ox->add_option("--out", onnx_out, "folder for the three files (default: the model folder)");
  ox->callback([] { std::printf("wrote encoder.onnx, denoiser.onnx and onnx.json to %s\n", infer::export_onnx(model, onnx_out).c_str()); });
}

}  // namespace tddm::cli
