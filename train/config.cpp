#include "train/config.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "util/error.h"
#include "util/fields.h"
#include "util/threads.h"

namespace tddm::train {

namespace {

// Every training key but "model" and "inference" (their own tables: nn/config.h, nn/sampler_options.h),
// keyed from the root of the config file.
const Fields<TrainConfig>& train_fields() {
  using C = TrainConfig;
  static const Fields<C> f =
      Fields<C>()
          .add_at<std::vector<std::string>>("data.train", [](auto& c) -> auto& { return c.data.train; })
          .add_at<std::vector<std::string>>("data.val", [](auto& c) -> auto& { return c.data.val; })
          .add_at<int>("data.generate.scenarios", [](auto& c) -> auto& { return c.data.generate_scenarios; }, at_least(0))
          .add_at<int>("data.generate.val_scenarios", [](auto& c) -> auto& { return c.data.generate_val_scenarios; }, at_least(0))
          .add_at<uint64_t>("data.generate.seed", [](auto& c) -> auto& { return c.data.generate_seed; })
          .add_at<uint64_t>("data.generate.val_seed", [](auto& c) -> auto& { return c.data.generate_val_seed; })
          .add_at<std::string>("data.cache", [](auto& c) -> auto& { return c.data.cache; })
          .add_at<std::string>("data.stats", [](auto& c) -> auto& { return c.data.stats; })
          .add_at<std::string>("data.anchors", [](auto& c) -> auto& { return c.data.anchors; })
          .add_at<uint64_t>("data.anchor_seed", [](auto& c) -> auto& { return c.data.anchor_seed; })
          .add_at<int>("data.workers", [](auto& c) -> auto& { return c.data.workers; }, at_least(0))
          .add_at<int>("data.shuffle_window", [](auto& c) -> auto& { return c.data.shuffle_window; }, at_least(1))
          .add_at<bool>("data.augment", [](auto& c) -> auto& { return c.data.augment; })
          .add_at<double>("data.augment_probability", [](auto& c) -> auto& { return c.data.augment_options.probability; },
                          within(0.0, 1.0))
          .add_at<double>("data.augment_min_speed", [](auto& c) -> auto& { return c.data.augment_options.min_speed; })
          .add_custom(
              "data.augment_half_width", [](const C& c, json& j) { j = c.data.augment_options.half_width; },
              [](C& c, const json& j, const std::string& src) {
                const auto w = get<std::vector<double>>(j, "data.augment_half_width", src);
                TDDM_CHECK(w.size() == 7, src, ": key 'data.augment_half_width' must hold 7 numbers (x, y, yaw, vx, vy, ax, ay)");
                for (size_t i = 0; i < 7; ++i) {
                  TDDM_CHECK(std::isfinite(w[i]) && w[i] >= 0, src, ": key 'data.augment_half_width' must hold non-negative numbers");
                  c.data.augment_options.half_width[i] = w[i];
                }
              })
          .add_at<double>("data.state_dropout", [](auto& c) -> auto& { return c.data.augment_options.state_dropout; }, within(0.0, 1.0))
          .add_at<double>("data.speed_retime", [](auto& c) -> auto& { return c.data.augment_options.speed_retime; }, within(0.0, 1.0))
          .add_custom(
              "data.speed_retime_factor", [](const C& c, json& j) { j = c.data.augment_options.retime_factor; },
              [](C& c, const json& j, const std::string& src) {
                const auto f = get<std::vector<double>>(j, "data.speed_retime_factor", src);
                TDDM_CHECK(f.size() == 2 && f[0] >= 0 && f[0] <= f[1] && f[1] <= data::kMaxRetimeFactor, src,
                           ": key 'data.speed_retime_factor' must be [low, high] with 0 <= low <= high <= ",
                           data::kMaxRetimeFactor);
                c.data.augment_options.retime_factor = {f[0], f[1]};
              })
          .add_at<double>("data.speed_retime_accel", [](auto& c) -> auto& { return c.data.augment_options.retime_accel; },
                          finite_positive())
          .add_at<double>("data.speed_retime_decel", [](auto& c) -> auto& { return c.data.augment_options.retime_decel; },
                          finite_positive())
          .add_at<double>("data.speed_retime_min_speed", [](auto& c) -> auto& { return c.data.augment_options.retime_min_speed; },
                          at_least(0.0))
          .add_at<double>("data.limit_dropout", [](auto& c) -> auto& { return c.data.augment_options.limit_dropout; }, within(0.0, 1.0))
          .add_at<std::vector<std::string>>("data.scenario_types", [](auto& c) -> auto& { return c.data.scenario_types; })
          .add_at<int>("data.val_samples", [](auto& c) -> auto& { return c.data.val_samples; }, at_least(0))
          .add_at<double>("optimizer.lr", [](auto& c) -> auto& { return c.optim.lr; }, finite_positive())
          .add_at<double>("optimizer.weight_decay", [](auto& c) -> auto& { return c.optim.weight_decay; }, at_least(0.0))
          .add_custom(
              "optimizer.betas", [](const C& c, json& j) { j = {c.optim.beta1, c.optim.beta2}; },
              [](C& c, const json& j, const std::string& src) {
                const auto b = get<std::vector<double>>(j, "optimizer.betas", src);
                TDDM_CHECK(b.size() == 2 && b[0] >= 0 && b[0] < 1 && b[1] >= 0 && b[1] < 1, src,
                           ": key 'optimizer.betas' must hold two numbers in [0, 1)");
                c.optim.beta1 = b[0], c.optim.beta2 = b[1];
              })
          .add_at<double>("optimizer.eps", [](auto& c) -> auto& { return c.optim.eps; }, finite_positive())
          .add_at<double>("optimizer.grad_clip", [](auto& c) -> auto& { return c.optim.grad_clip; }, at_least(0.0))
          .add_at<int>("optimizer.warmup_steps", [](auto& c) -> auto& { return c.optim.warmup_steps; }, at_least(0))
          .add_at<std::string>("optimizer.schedule", [](auto& c) -> auto& { return c.optim.schedule; }, one_of({"constant", "cosine"}))
          .add_at<double>("optimizer.min_lr", [](auto& c) -> auto& { return c.optim.min_lr; }, at_least(0.0))
          .add_at<double>("optimizer.ema_decay", [](auto& c) -> auto& { return c.optim.ema_decay; }, from_below(0.0, 1.0))
          .add_at<bool>("optimizer.ema_warmup", [](auto& c) -> auto& { return c.optim.ema_warmup; })
          .add_at<double>("diffusion.t_min", [](auto& c) -> auto& { return c.objective.t_min; }, finite_positive())
          .add_at<double>("diffusion.t_max", [](auto& c) -> auto& { return c.objective.t_max; }, within(0.0, 1.0))
          .add_at<bool>("diffusion.independent_noise", [](auto& c) -> auto& { return c.objective.independent_noise; })
          .add_at<double>("loss.lambda", [](auto& c) -> auto& { return c.objective.lambda; }, at_least(0.0))
          .add_at<double>("loss.gamma", [](auto& c) -> auto& { return c.objective.gamma; }, at_least(0.0))
          .add_at<double>("loss.kept_slot", [](auto& c) -> auto& { return c.objective.kept_slot; }, at_least(0.0))
          .add_custom(
              "loss.channel_weights",
              [](const C& c, json& j) { j = std::vector<double>(c.objective.channel_weights.begin(), c.objective.channel_weights.end()); },
              [](C& c, const json& j, const std::string& src) {
                const auto w = get<std::vector<double>>(j, "loss.channel_weights", src);
                bool ok = w.size() == 4, any = false;
                for (double v : w) ok = ok && std::isfinite(v) && v >= 0, any = any || v > 0;
                TDDM_CHECK(ok && any, src, ": key 'loss.channel_weights' must hold four non-negative numbers (x, y, cos, sin), not all 0");
                std::copy(w.begin(), w.end(), c.objective.channel_weights.begin());
              })
          .add("batch_size", &C::batch_size, at_least(1))
          .add("shards", &C::shards, at_least(1))
          .add("steps", &C::steps, at_least<int64_t>(0))
          .add("epochs", &C::epochs, at_least(0.0))
          .add("end_step", &C::end_step, at_least<int64_t>(0))
          .add("time_limit_s", &C::time_limit_s, at_least(0.0))
          .add("seed", &C::seed)
          .add("threads", &C::threads, within(0, max_threads()))
          .add("log.every", &C::log_every, at_least(1))
          .add("log.val_every", &C::val_every, at_least(1))
          .add("log.checkpoint_every", &C::checkpoint_every, at_least(1))
          .add("log.keep_every", &C::keep_every, at_least(0))
          .add("log.progress", &C::progress)
          .add("out", &C::out)
          .add("init", &C::init)
          .add("init_new_parameters", &C::init_new_parameters)
          .add("init_only", &C::init_only)
          .add("freeze", &C::freeze)
          .add("nan_policy", &C::nan_policy, one_of({"stop", "skip"}));
  return f;
}

// The sampler's keys as stored with a run: "t_max" may stay null (the objective's).
json inference_defaults() {
  json j = nn::SamplerOptions{}.to_json();
  j["t_max"] = nullptr;
  return j;
}

}  // namespace

json train_defaults() {
  json j = train_fields().defaults();
  j["model"] = nullptr;  // object or path: checked against the model schema separately
  j["inference"] = inference_defaults();
  return j;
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

// The rules that involve more than one key (each key's own range is in train_fields()).
void validate(const TrainConfig& c, const std::string& src) {
  TDDM_CHECK(c.end_step == 0 || c.steps == 0 || c.end_step <= c.steps, src, ": key 'end_step' (", c.end_step,
             ") must lie within the schedule's 'steps' (", c.steps, ")");
  TDDM_CHECK(c.shards <= c.batch_size, src, ": key 'shards' must lie in [1, batch_size]");
  TDDM_CHECK(c.steps > 0 || c.epochs > 0 || c.time_limit_s > 0, src, ": set 'steps', 'epochs' or 'time_limit_s'");
  TDDM_CHECK(c.objective.t_min < c.objective.t_max, src, ": keys 'diffusion.t_min' < 'diffusion.t_max' <= 1 required");
  const bool generated = c.data.train.empty();
  TDDM_CHECK(!generated || c.data.generate_scenarios > 0, src,
             ": set 'data.train' (scene files) or 'data.generate.scenarios' (> 0) to generate them");
  TDDM_CHECK(c.init_only.empty() || !c.init.empty(), src, ": key 'init_only' needs 'init' (the folder to load from)");
  TDDM_CHECK(c.init_only.empty() || !c.init_new_parameters, src,
             ": keys 'init_only' and 'init_new_parameters' exclude each other (init_only already leaves the rest fresh)");
  TDDM_CHECK(c.freeze.empty() || !c.init.empty(), src, ": key 'freeze' needs 'init' (it keeps the loaded weights)");
  for (const auto* key : {&c.init_only, &c.freeze})
    for (const auto& p : *key)
      TDDM_CHECK(!p.empty(), src, ": key '", key == &c.init_only ? "init_only" : "freeze", "' holds an empty prefix");
  c.inference.check(src, "inference.");
}

}  // namespace

json stage_json(const json& resolved_base, const json& stage) {
  json j = resolved_base;
  j.erase("stages");
  merge_into(j, stage);
  return j;
}

namespace {

// Each stage a JSON object without the keys a stage cannot change, which resolves over the base:
// a misspelled key or a bad value names the stage.
std::vector<json> checked_stages(const json& stages, const json& resolved_base, const std::string& src) {
  TDDM_CHECK(stages.is_array(), src, ": key 'stages' must be a list of partial configs");
  std::vector<json> out;
  for (size_t k = 0; k < stages.size(); ++k) {
    const std::string where = cat(src, ": stages[", k, "]");
    TDDM_CHECK(stages[k].is_object(), where, " must be a JSON object (keys laid over the config)");
    for (const char* key : {"out", "init", "stages", "include"})
      TDDM_CHECK(!stages[k].contains(key), where, ": key '", key, "' cannot change between stages (stage 1 takes the "
                 "config's; each later stage starts from the one before's weights)");
    train_config_from_json(stage_json(resolved_base, stages[k]), where);
    out.push_back(stages[k]);
  }
  TDDM_CHECK(out.size() != 1, src, ": key 'stages' holds one stage: lay its keys over the config instead");
  return out;
}

}  // namespace

TrainConfig train_config_from_json(const json& user, const std::string& src) {
  TDDM_CHECK(!user.contains("switches"), src, ": key 'switches' is gone: set model.decoder.segments (N), "
             "model.decoder.groups, model.decoder.td_adaln, diffusion.independent_noise and inference.asymmetric_cfg");
  json j = user;
  json model_json = j.value("model", json());
  j.erase("model");
  const json stages = j.value("stages", json::array());
  j.erase("stages");
  j = resolve_config(train_defaults(), j, src);
  TrainConfig c;
  train_fields().read_into(c, j, src);
  train_fields().check(c, src);
  json model = resolve_model(model_json, src, c.model_source);
  c.model = nn::ModelConfig::from_json(model, c.model_source);
  // The sampler: every key stored; t_max left null follows the objective.
  json inference = j["inference"];
  if (inference["t_max"].is_null()) inference["t_max"] = c.objective.t_max;
  nn::SamplerOptions::fields().read_into(c.inference, inference, src);
  validate(c, src);

  j["model"] = c.model.to_json();
  j["inference"] = c.inference.to_json();
  c.stages = checked_stages(stages, j, src);
  if (!c.stages.empty()) j["stages"] = c.stages;
  c.resolved = j;
  return c;
}

TrainConfig load_train_config(const std::string& path, const std::vector<std::string>& overrides) {
  // Each file's model (a path, relative to that file, or an object with an include) is read before the
  // files merge: an including file's "model" object then lays keys over the included file's model
  // (configs/ablation), and overrides reach into it.
  std::string model_source;
  json j = load_json_file(path, [&](json& doc, const std::string& file) {
    if (doc.contains("model") && !doc["model"].is_null()) doc["model"] = resolve_model(doc["model"], file, model_source);
  });
  apply_overrides(j, overrides);
  TrainConfig c = train_config_from_json(j, path);
  if (!model_source.empty()) c.model_source = model_source;
  return c;
}

}  // namespace tddm::train
