#include "train/config.h"

#include <cmath>
#include <filesystem>

#include "util/error.h"

namespace tddm::train {

json train_defaults() {
  return {
      {"model", nullptr},  // object or path: checked against the model schema separately
      {"switches", {{"tokenization", 4}, {"groups", 2}, {"td_adaln", true}, {"independent_noise", true}, {"asymmetric_cfg", true}}},
      {"data",
       {{"train", json::array()},
        {"val", json::array()},
        {"generate", {{"scenarios", 0}, {"val_scenarios", 0}, {"seed", 1}, {"val_seed", 2}}},
        {"cache", "cache"},
        {"stats", ""},
        {"anchors", ""},
        {"anchor_seed", 0},
        {"workers", 2},
        {"shuffle_window", 16},
        {"augment", true},
        {"augment_probability", 0.5},
        {"augment_min_speed", 2.0},
        {"augment_half_width", {0.0, 0.75, 0.35, 1.0, 0.5, 0.2, 0.1}},
        {"state_dropout", 0.0},
        {"speed_retime", 0.0},
        {"speed_retime_factor", {0.0, 1.0}},
        {"speed_retime_accel", 1.5},
        {"speed_retime_min_speed", 2.0},
        {"limit_dropout", 0.0},
        {"scenario_types", json::array()},
        {"val_samples", 512}}},
      {"optimizer",
       {{"lr", 5e-4},
        {"weight_decay", 0.01},
        {"betas", {0.9, 0.999}},
        {"eps", 1e-8},
        {"grad_clip", 5.0},
        {"warmup_steps", 500},
        {"schedule", "constant"},
        {"min_lr", 0.0},
        {"ema_decay", 0.999},
        {"ema_warmup", true}}},
      {"diffusion", {{"t_min", 1e-3}, {"t_max", 1.0}}},
      {"loss", {{"lambda", 1.0}, {"gamma", 1.0}}},
      {"inference", {{"steps", 2}, {"cfg_scale", 1.25}, {"t_max", nullptr}}},
      {"batch_size", 64},
      {"shards", 2},
      {"steps", 0},
      {"epochs", 0.0},
      {"time_limit_s", 0.0},
      {"seed", 3407},
      {"threads", 0},
      {"log", {{"every", 50}, {"val_every", 500}, {"checkpoint_every", 1000}, {"keep_every", 0}, {"progress", true}}},
      {"out", ""},
      {"init", ""},
      {"init_new_parameters", false},
      {"nan_policy", "stop"},
  };
}

namespace {

// The model config: inline object, or a path resolved relative to the config file.
json resolve_model(const json& model, const std::string& config_path, std::string& source) {
  if (model.is_null()) {
    source = "defaults";
    return json::object();
  }
  if (model.is_string()) {
    auto p = std::filesystem::path(model.get<std::string>());
    if (p.is_relative() && !std::filesystem::exists(p)) p = std::filesystem::path(config_path).parent_path() / p;
    source = p.string();
    return load_json_file(source);
  }
  TDDM_CHECK(model.is_object(), config_path, ": key 'model' must be a model config object or a path");
  if (model.contains("include")) {
    // {"include": "model.json", ...}: that file, with this object's keys laid over it.
    TDDM_CHECK(model["include"].is_string(), config_path, ": key 'model.include' must be a path");
    json rest = model;
    rest.erase("include");
    json base = resolve_model(model["include"], config_path, source);
    base.merge_patch(rest);
    return base;
  }
  source = config_path;
  return model;
}

template <class T>
T at(const json& j, const std::string& key, const std::string& src) {
  return get<T>(j, key, src);
}

void validate(const TrainConfig& c, const std::string& src) {
  TDDM_CHECK(c.batch_size > 0, src, ": key 'batch_size' must be positive");
  TDDM_CHECK(c.shards >= 1 && c.shards <= c.batch_size, src, ": key 'shards' must lie in [1, batch_size]");
  TDDM_CHECK(c.steps >= 0 && c.epochs >= 0, src, ": keys 'steps' and 'epochs' must not be negative");
  TDDM_CHECK(c.steps > 0 || c.epochs > 0 || c.time_limit_s > 0, src, ": set 'steps', 'epochs' or 'time_limit_s'");
  TDDM_CHECK(c.optim.lr > 0, src, ": key 'optimizer.lr' must be positive");
  TDDM_CHECK(c.optim.beta1 >= 0 && c.optim.beta1 < 1 && c.optim.beta2 >= 0 && c.optim.beta2 < 1, src,
             ": key 'optimizer.betas' must lie in [0, 1)");
  TDDM_CHECK(c.optim.schedule == "constant" || c.optim.schedule == "cosine", src,
             ": key 'optimizer.schedule' must be \"constant\" or \"cosine\", got \"", c.optim.schedule, "\"");
  TDDM_CHECK(c.optim.ema_decay >= 0 && c.optim.ema_decay < 1, src, ": key 'optimizer.ema_decay' must lie in [0, 1)");
  TDDM_CHECK(c.objective.t_min > 0 && c.objective.t_min < c.objective.t_max && c.objective.t_max <= 1.0, src,
             ": keys 'diffusion.t_min' < 'diffusion.t_max' <= 1 required");
  TDDM_CHECK(c.nan_policy == "stop" || c.nan_policy == "skip", src, ": key 'nan_policy' must be \"stop\" or \"skip\"");
  TDDM_CHECK(c.log_every > 0 && c.val_every > 0 && c.checkpoint_every > 0, src, ": log intervals must be positive");
  TDDM_CHECK(c.keep_every >= 0, src, ": key 'log.keep_every' must be >= 0 (0 = keep no step checkpoints)");
  const bool generated = c.data.train.empty();
  TDDM_CHECK(!generated || c.data.generate_scenarios > 0, src,
             ": set 'data.train' (scene files) or 'data.generate.scenarios' (> 0) to generate them");
  TDDM_CHECK(c.data.val_samples >= 0 && c.data.workers >= 0, src, ": keys 'data.val_samples' and 'data.workers' must not be negative");
  if (c.switches.asymmetric_cfg)
    TDDM_CHECK(c.switches.groups % 2 == 0, src, ": key 'switches.asymmetric_cfg' needs an even 'switches.groups' (got ",
               c.switches.groups, ")");
  TDDM_CHECK(c.inference.steps >= 1, src, ": key 'inference.steps' must be >= 1");
}

}  // namespace

TrainConfig train_config_from_json(const json& user, const std::string& src) {
  json defaults = train_defaults();
  json j = user;
  json model_json = j.value("model", json());
  j.erase("model");
  j = resolve_config(defaults, j, src);
  TrainConfig c;
  // Switches override the model's decoder (Table 2 names the run's switches, not the model file's).
  c.switches.tokenization = at<int>(j, "switches.tokenization", src);
  c.switches.groups = at<int>(j, "switches.groups", src);
  c.switches.td_adaln = at<bool>(j, "switches.td_adaln", src);
  c.switches.independent_noise = at<bool>(j, "switches.independent_noise", src);
  c.switches.asymmetric_cfg = at<bool>(j, "switches.asymmetric_cfg", src);
  TDDM_CHECK(c.switches.tokenization >= 1 && 80 % c.switches.tokenization == 0, src, ": key 'switches.tokenization' (",
             c.switches.tokenization, ") must divide the 80 future waypoints");
  TDDM_CHECK(c.switches.groups >= 1 && c.switches.tokenization % c.switches.groups == 0, src, ": key 'switches.groups' (",
             c.switches.groups, ") must divide 'switches.tokenization' (", c.switches.tokenization, ")");
  if (c.switches.tokenization == 1) {
    TDDM_CHECK(c.switches.groups == 1 || !user.contains("switches") || !user["switches"].contains("groups"), src,
               ": key 'switches.groups' must be 1 when switches.tokenization = 1");
    c.switches.groups = 1;
    c.switches.asymmetric_cfg = false;  // needs two or more groups
    c.switches.independent_noise = false;
  }
  json model = resolve_model(model_json, src, c.model_source);
  model["decoder"]["segments"] = c.switches.tokenization;
  model["decoder"]["groups"] = c.switches.groups;
  model["decoder"]["td_adaln"] = c.switches.td_adaln;
  c.model = nn::ModelConfig::from_json(model, c.model_source);

  c.data.train = at<std::vector<std::string>>(j, "data.train", src);
  c.data.val = at<std::vector<std::string>>(j, "data.val", src);
  c.data.generate_scenarios = at<int>(j, "data.generate.scenarios", src);
  c.data.generate_val_scenarios = at<int>(j, "data.generate.val_scenarios", src);
  c.data.generate_seed = at<uint64_t>(j, "data.generate.seed", src);
  c.data.generate_val_seed = at<uint64_t>(j, "data.generate.val_seed", src);
  c.data.cache = at<std::string>(j, "data.cache", src);
  c.data.stats = at<std::string>(j, "data.stats", src);
  c.data.anchors = at<std::string>(j, "data.anchors", src);
  c.data.anchor_seed = at<uint64_t>(j, "data.anchor_seed", src);
  c.data.workers = at<int>(j, "data.workers", src);
  c.data.shuffle_window = at<int>(j, "data.shuffle_window", src);
  c.data.augment = at<bool>(j, "data.augment", src);
  c.data.augment_options.probability = at<double>(j, "data.augment_probability", src);
  c.data.augment_options.min_speed = at<double>(j, "data.augment_min_speed", src);
  const auto widths = at<std::vector<double>>(j, "data.augment_half_width", src);
  TDDM_CHECK(widths.size() == 7, src, ": key 'data.augment_half_width' must hold 7 numbers (x, y, yaw, vx, vy, ax, ay)");
  for (size_t i = 0; i < 7; ++i) {
    TDDM_CHECK(std::isfinite(widths[i]) && widths[i] >= 0, src, ": key 'data.augment_half_width' must hold non-negative numbers");
    c.data.augment_options.half_width[i] = widths[i];
  }
  TDDM_CHECK(c.data.augment_options.probability >= 0 && c.data.augment_options.probability <= 1, src,
             ": key 'data.augment_probability' must be in [0, 1]");
  c.data.augment_options.state_dropout = at<double>(j, "data.state_dropout", src);
  TDDM_CHECK(c.data.augment_options.state_dropout >= 0 && c.data.augment_options.state_dropout <= 1, src,
             ": key 'data.state_dropout' must be in [0, 1]");
  auto& ao = c.data.augment_options;
  ao.speed_retime = at<double>(j, "data.speed_retime", src);
  TDDM_CHECK(ao.speed_retime >= 0 && ao.speed_retime <= 1, src, ": key 'data.speed_retime' must be in [0, 1]");
  const auto factor = at<std::vector<double>>(j, "data.speed_retime_factor", src);
  TDDM_CHECK(factor.size() == 2 && factor[0] >= 0 && factor[0] <= factor[1] && factor[1] <= 1, src,
             ": key 'data.speed_retime_factor' must be [low, high] with 0 <= low <= high <= 1");
  ao.retime_factor = {factor[0], factor[1]};
  ao.retime_accel = at<double>(j, "data.speed_retime_accel", src);
  TDDM_CHECK(ao.retime_accel > 0 && std::isfinite(ao.retime_accel), src, ": key 'data.speed_retime_accel' must be positive");
  ao.retime_min_speed = at<double>(j, "data.speed_retime_min_speed", src);
  TDDM_CHECK(ao.retime_min_speed >= 0 && std::isfinite(ao.retime_min_speed), src,
             ": key 'data.speed_retime_min_speed' must be >= 0");
  ao.limit_dropout = at<double>(j, "data.limit_dropout", src);
  TDDM_CHECK(ao.limit_dropout >= 0 && ao.limit_dropout <= 1, src, ": key 'data.limit_dropout' must be in [0, 1]");
  c.data.scenario_types = at<std::vector<std::string>>(j, "data.scenario_types", src);
  c.data.val_samples = at<int>(j, "data.val_samples", src);

  c.optim.lr = at<double>(j, "optimizer.lr", src);
  c.optim.weight_decay = at<double>(j, "optimizer.weight_decay", src);
  const auto betas = at<std::vector<double>>(j, "optimizer.betas", src);
  TDDM_CHECK(betas.size() == 2, src, ": key 'optimizer.betas' must hold two numbers");
  c.optim.beta1 = betas[0], c.optim.beta2 = betas[1];
  c.optim.eps = at<double>(j, "optimizer.eps", src);
  c.optim.grad_clip = at<double>(j, "optimizer.grad_clip", src);
  c.optim.warmup_steps = at<int>(j, "optimizer.warmup_steps", src);
  c.optim.schedule = at<std::string>(j, "optimizer.schedule", src);
  c.optim.min_lr = at<double>(j, "optimizer.min_lr", src);
  c.optim.ema_decay = at<double>(j, "optimizer.ema_decay", src);
  c.optim.ema_warmup = at<bool>(j, "optimizer.ema_warmup", src);
  c.objective.t_min = at<double>(j, "diffusion.t_min", src);
  c.objective.t_max = at<double>(j, "diffusion.t_max", src);
  c.objective.lambda = at<double>(j, "loss.lambda", src);
  c.objective.gamma = at<double>(j, "loss.gamma", src);
  c.inference.steps = at<int>(j, "inference.steps", src);
  c.inference.cfg_scale = at<double>(j, "inference.cfg_scale", src);
  c.inference.t_max = j["inference"]["t_max"].is_null() ? c.objective.t_max : at<double>(j, "inference.t_max", src);
  c.batch_size = at<int>(j, "batch_size", src);
  c.shards = at<int>(j, "shards", src);
  c.steps = at<int64_t>(j, "steps", src);
  c.epochs = at<double>(j, "epochs", src);
  c.time_limit_s = at<double>(j, "time_limit_s", src);
  c.seed = at<uint64_t>(j, "seed", src);
  c.threads = at<int>(j, "threads", src);
  c.log_every = at<int>(j, "log.every", src);
  c.val_every = at<int>(j, "log.val_every", src);
  c.checkpoint_every = at<int>(j, "log.checkpoint_every", src);
  c.keep_every = at<int>(j, "log.keep_every", src);
  c.progress = at<bool>(j, "log.progress", src);
  c.out = at<std::string>(j, "out", src);
  c.init = at<std::string>(j, "init", src);
  c.init_new_parameters = at<bool>(j, "init_new_parameters", src);
  c.nan_policy = at<std::string>(j, "nan_policy", src);
  validate(c, src);

  j["model"] = c.model.to_json();
  j["switches"] = {{"tokenization", c.switches.tokenization}, {"groups", c.switches.groups}, {"td_adaln", c.switches.td_adaln},
                   {"independent_noise", c.switches.independent_noise}, {"asymmetric_cfg", c.switches.asymmetric_cfg}};
  j["inference"]["t_max"] = c.inference.t_max;
  c.resolved = j;
  return c;
}

TrainConfig load_train_config(const std::string& path, const std::vector<std::string>& overrides) {
  json j = load_json_file(path);
  // A model given as a path is read first (relative to this file), so overrides can reach into it.
  std::string model_source;
  if (j.contains("model")) j["model"] = resolve_model(j["model"], path, model_source);
  apply_overrides(j, overrides);
  TrainConfig c = train_config_from_json(j, path);
  if (!model_source.empty()) c.model_source = model_source;
  return c;
}

}  // namespace tddm::train
