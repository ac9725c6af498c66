// tddm info: parameter counts per module and forward FLOPs per sample of a model config.
#include <cstdio>

#include "nn/model.h"
#include "nn/scene_buffers.h"
#include "cli/cli.h"
#include "train/config.h"

namespace tddm::cli {

using nn::Var;
namespace ag = tddm::ag;

namespace {

struct InfoOptions {
  std::string config;
  std::vector<std::string> overrides;
  bool json = false;
  int agents = 20, lanes = 40, statics = 3;
};

// Forward FLOPs (2 per multiply-add, GEMM-bound ops) of one sample: the encoders once, the decoder once
// on all M anchors; no-grad, batch 1, at the stated occupancy.
std::pair<double, double> forward_flops(nn::TddmModel& model, const InfoOptions& o) {
  nn::SceneBuffers scene = nn::random_scene(1, o.agents, o.statics, o.lanes, 1);
  ag::Tape<float> tape;
  ag::NoGradGuard<float> guard(tape);
  nn::Context ctx{tape, model.params()};
  nn::Encoded enc = model.encode(ctx, scene.view());
  nn::Decoder::Cache cache = model.precompute(ctx, enc);
  const double encoder = tape.flops();
  const auto& c = model.config();
  const int64_t M = c.decoder.anchors;
  Var noisy = tape.constant(tape.alloc_zeroed(ag::Shape{1, M, c.future, 4}));
  model.decode(ctx, enc, cache, noisy, std::vector<float>(size_t(M * c.decoder.groups), 0.5f));
  return {encoder, tape.flops() - encoder};
}

// A model config file, or a training config (its "model"): the same key=value overrides as tddm train
// take then.
nn::ModelConfig model_of(const std::string& path, const std::vector<std::string>& overrides) {
  const json j = load_json_file(path);
  if (j.contains("model") || j.contains("data"))
    return train::load_train_config(path, overrides).model;
  return nn::load_model_config(path, overrides);
}

void run_info(const InfoOptions& o) {
  const nn::ModelConfig cfg = model_of(o.config, o.overrides);
  nn::TddmModel model(cfg);
  const auto n = model.counts();
  const auto [enc_flops, dec_flops] = forward_flops(model, o);
  if (o.json) {
    json j = {{"config", o.config},
              {"parameters",
               {{"encoder", n.encoder},
                {"encoder.agents", n.agents},
                {"encoder.static", n.statics},
                {"encoder.lanes", n.lanes},
                {"encoder.fusion", n.fusion},
                {"encoder.position_embedding", n.position_embedding},
                {"encoder.ego_state_token", n.ego_state_token},
                {"route_encoder", n.route_encoder},
                {"decoder", n.decoder},
                {"total", n.total}}},
              {"occupancy", {{"agents", o.agents}, {"static", o.statics}, {"lanes", o.lanes}}},
              {"forward_flops_per_sample",
               {{"encoders", enc_flops}, {"decoder_call", dec_flops}, {"total_one_call", enc_flops + dec_flops}}}};
    std::printf("%s\n", j.dump(2).c_str());
    return;
  }
  std::printf("model %s: D = %d, %d heads, M = %d anchors, N = %d segments, G = %d groups, layout %s, TD-AdaLN %s\n",
              o.config.c_str(), cfg.hidden, cfg.heads, cfg.decoder.anchors, cfg.decoder.segments, cfg.decoder.groups,
              cfg.decoder.layout.c_str(), cfg.decoder.td_adaln ? "on" : "off");
  std::printf("%-34s %12s\n", "module", "parameters");
  auto row = [](const char* name, int64_t v) { std::printf("%-34s %12lld\n", name, (long long)v); };
  row("encoder", n.encoder);
  row("  agents", n.agents);
  row("  static objects", n.statics);
  row("  lanes", n.lanes);
  row("  fusion", n.fusion);
  row("  position embedding", n.position_embedding);
  row("  ego-state token", n.ego_state_token);
  row("route_encoder", n.route_encoder);
  row("decoder", n.decoder);
  row("total", n.total);
  std::printf("forward FLOPs per sample at %d agents, %d static, %d lanes: encoders %.1f M, one decoder call %.1f M "
              "(both paths of asymmetric CFG at one anchor each after pruning cost less)\n",
              o.agents, o.statics, o.lanes, enc_flops * 1e-6, dec_flops * 1e-6);
}

}  // namespace

void add_model_commands(CLI::App& app) {
  static InfoOptions info;
  auto* cmd = app.add_subcommand("info", "parameter counts and forward FLOPs of a model config");
  cmd->add_option("--config", info.config, "model config JSON (or a training config)")->required();
  cmd->add_flag("--json", info.json, "print JSON");
  cmd->add_option("--agents", info.agents, "occupancy for FLOPs: agents")->capture_default_str();
  cmd->add_option("--lanes", info.lanes, "occupancy for FLOPs: lanes")->capture_default_str();
  cmd->add_option("--static", info.statics, "occupancy for FLOPs: static objects")->capture_default_str();
  cmd->add_option("overrides", info.overrides, "key=value overrides of the config");
  cmd->callback([] { run_info(info); });
}

}  // namespace tddm::cli
