#include "train/trainer.h"

#include <atomic>
#include <cmath>
#include <cstdio>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <tuple>

#include "autograd/ops.h"
#include "data/anchors.h"
#include "nn/safetensors.h"
#include "train/checkpoint.h"
#include "train/init.h"
#include "train/step.h"
#include "util/config.h"
#include "util/dist.h"
#include "util/error.h"
#include "util/files.h"
#include "util/progress.h"
#include "util/threads.h"

namespace tddm::train {

namespace ag = tddm::ag;

namespace {

std::atomic<bool> g_interrupted{false};
void on_sigint(int) { g_interrupted = true; }

// Keeps the metrics lines up to `step` (a resumed run continues the file exactly).
void truncate_metrics(const std::string& path, int64_t step) {
  if (!file_exists(path)) return;
  std::istringstream in(read_text(path));
  std::string line, kept;
  for (int64_t number = 1; std::getline(in, line); ++number) {
    if (line.empty()) continue;
    if (parse_json_line(line, path, number).value("step", int64_t(0)) <= step) kept += line + "\n";
  }
  write_text_atomic(path, kept);
}

json val_json(const ValMetrics& v) {
  return {{"val_loss", v.loss},         {"val_l1", v.l1},           {"val_continuity", v.continuity},
          {"val_bce", v.bce},           {"val_accuracy", v.accuracy}, {"val_top_ade", v.top_ade},
          {"val_top_fde", v.top_fde},   {"val_min_ade", v.min_ade}, {"val_min_fde", v.min_fde},
          {"val_samples", v.samples}};
}

}  // namespace

struct Trainer::Impl {
  TrainConfig cfg;
  RunData files;
  std::string out;
  data::NormStats stats;
  std::unique_ptr<Objective> objective;
  std::unique_ptr<ShardedStep> step;
  std::unique_ptr<data::Loader> loader;
  std::vector<data::SceneBatch> val;
  AdamW adam;
  TrainState state;
  int64_t total_steps = 0;  // the schedule's length (the learning rate's horizon)
  int64_t end_step = 0;     // where this run ends: total_steps, or earlier for a cut schedule

  std::string path(const std::string& name) const { return (std::filesystem::path(out) / name).string(); }
};

Trainer::Trainer(TrainConfig cfg, RunData files, std::string out, bool resume) : impl_(std::make_unique<Impl>()) {
  Impl& s = *impl_;
  s.cfg = std::move(cfg);
  s.files = std::move(files);
  s.out = std::move(out);
  TDDM_CHECK(!s.out.empty(), "train: no run folder (set 'out' or pass --out)");
  make_dirs(s.out);
  set_num_threads(s.cfg.threads);
  s.stats = s.files.stats == "diffusion_planner" || s.files.stats.empty() ? data::NormStats::diffusion_planner()
                                                                          : data::NormStats::load(s.files.stats);
  const data::Anchors anchors = data::Anchors::load(s.files.anchors);
  TDDM_CHECK(anchors.k == s.cfg.model.decoder.anchors, s.files.anchors, ": holds ", anchors.k,
             " anchors, the model has decoder.anchors = ", s.cfg.model.decoder.anchors);
  std::vector<float> current(4);
  const float origin[3] = {0, 0, 0};
  s.stats.normalize_trajectory(origin, 1, current.data());
  s.objective = std::make_unique<Objective>(s.cfg, anchors.normalized(s.stats), current);

  model_ = std::make_unique<nn::TddmModel>(s.cfg.model);
  model_->initialize(s.cfg.seed);
  if (!resume && !s.cfg.init.empty()) {
    const auto fresh =
        init_from_model_folder(s.cfg.init, s.cfg.model, *model_, s.cfg.init_new_parameters, s.cfg.init_only);
    if (s.cfg.init_only.empty())
      for (const auto& name : fresh) std::fprintf(stderr, "init: %s is not in %s: it starts fresh\n", name.c_str(), s.cfg.init.c_str());
    else
      std::fprintf(stderr, "init: %d tensors from %s, %zu start fresh (init_only)\n",
                   model_->params().store().count() - int(fresh.size()), s.cfg.init.c_str(), fresh.size());
  }
  for (const auto& prefix : s.cfg.freeze)
    TDDM_CHECK(model_->params().freeze(prefix) > 0, "train: key 'freeze': the prefix '", prefix, "' names no parameter");
  ema_ = model_->params().store().values();
  s.adam = AdamW(ema_.size());
  s.adam.set_frozen(model_->params().frozen_mask());
  s.step = std::make_unique<ShardedStep>(*model_, *s.objective, s.cfg.shards);
  const bool writer = dist::world().rank == 0;  // under MPI only rank 0 writes files and prints

  data::LoaderOptions lo;
  lo.files = s.files.train;
  lo.batch_size = s.cfg.batch_size;
  lo.seed = s.cfg.seed;
  lo.workers = s.cfg.data.workers;
  lo.shuffle_window = s.cfg.data.shuffle_window;
  lo.scenario_types = s.cfg.data.scenario_types;
  lo.augment = s.cfg.data.augment_options;
  lo.augment.enabled = s.cfg.data.augment;
  lo.augment_seed = s.cfg.seed + 1;
  lo.stats = s.stats;
  lo.input_rules.ego_state_min_speed = s.cfg.model.encoder.ego_state_min_speed;  // validation keeps them (vo = lo)
  lo.input_rules.ego_route_pose = s.cfg.model.encoder.ego_route_pose;
  std::tie(lo.part_begin, lo.part_end) = s.step->rank_part(s.cfg.batch_size);  // this rank decodes its share only
  s.loader = std::make_unique<data::Loader>(lo);
  TDDM_CHECK(s.loader->batches_per_epoch() > 0, "train: ", s.loader->num_samples(), " training samples for batch_size ",
             s.cfg.batch_size);
  s.total_steps = s.cfg.steps > 0 ? s.cfg.steps
                  : s.cfg.epochs > 0 ? int64_t(std::ceil(s.cfg.epochs * double(s.loader->batches_per_epoch())))
                                     : std::numeric_limits<int64_t>::max() / 2;
  s.end_step = s.cfg.end_step > 0 ? std::min(s.cfg.end_step, s.total_steps) : s.total_steps;

  // Validation batches: evenly spaced samples of the validation files (of the training files if none).
  data::LoaderOptions vo = lo;
  vo.files = s.files.val.empty() ? s.files.train : s.files.val;
  vo.workers = 0;
  vo.augment.enabled = false;
  vo.augment.state_dropout = 0, vo.augment.speed_retime = 0, vo.augment.limit_dropout = 0;
  vo.shuffle = false;
  vo.part_begin = 0, vo.part_end = -1;
  data::Loader val_loader(vo);
  const int64_t nv = std::min<int64_t>(s.cfg.data.val_samples, val_loader.num_samples());
  std::vector<int64_t> pick;
  for (int64_t i = 0; i < nv; ++i) pick.push_back(val_loader.indices()[size_t(i * val_loader.num_samples() / nv)]);
  for (int64_t i = 0; i < nv; i += s.cfg.batch_size)
    s.val.push_back(val_loader.get(std::vector<int64_t>(pick.begin() + i, pick.begin() + std::min(nv, i + s.cfg.batch_size))));

  if (resume) {
    const std::string ck = s.path("checkpoint.h5");
    TDDM_CHECK(file_exists(ck), ck, ": no checkpoint to resume from");
    load_checkpoint(ck, *model_, ema_, s.adam, s.state);
    s.loader->restore(s.state.loader);
    if (writer) truncate_metrics(s.path("metrics.jsonl"), s.state.step);
  } else if (writer) {
    std::filesystem::remove(s.path("metrics.jsonl"));
    write_text_atomic(s.path("config.json"), s.cfg.resolved.dump(2) + "\n");
    save_run_data(s.files, s.path("files.json"));
    s.stats.save(s.path("stats.json"));
    anchors.save(s.path("anchors.h5"));
  }
}

void save_run_data(const RunData& d, const std::string& path) {
  const json j = {{"train", d.train}, {"val", d.val}, {"stats", d.stats}, {"anchors", d.anchors}};
  write_text_atomic(path, j.dump(2) + "\n");
}

RunData load_run_data(const std::string& path) {
  TDDM_CHECK(file_exists(path), path, ": missing (a run folder written by tddm train holds it)");
  const json j = load_json_file(path);
  const json schema = {{"train", json::array()}, {"val", json::array()}, {"stats", ""}, {"anchors", ""}};
  const json r = resolve_config(schema, j, path);
  RunData d;
  d.train = get<std::vector<std::string>>(r, "train", path);
  d.val = get<std::vector<std::string>>(r, "val", path);
  d.stats = get<std::string>(r, "stats", path);
  d.anchors = get<std::string>(r, "anchors", path);
  return d;
}

Trainer::~Trainer() = default;

int64_t Trainer::step() const { return impl_->state.step; }

TrainResult Trainer::run(int64_t stop_after) {
  Impl& s = *impl_;
  auto& store = model_->params().store();
  const auto& cfg = s.cfg;
  const bool writer = dist::world().rank == 0, distributed = dist::world().size > 1;
  std::ofstream metrics;
  if (writer) {
    metrics.open(s.path("metrics.jsonl"), std::ios::app);
    TDDM_CHECK(bool(metrics), s.path("metrics.jsonl"), ": cannot write");
  }

  auto run_validation = [&] {
    std::swap(store.values(), ema_);  // validate the EMA weights: what inference uses
    ValMetrics v = validate(*model_, *s.objective, s.stats, s.val, cfg.seed ^ 0x5eedull, cfg.inference.t_max);
    std::swap(store.values(), ema_);
    return v;
  };

  g_interrupted = false;
  auto previous = std::signal(SIGINT, on_sigint);
  const int64_t start_step = s.state.step;
  const int64_t todo = s.end_step - start_step;
  Progress bar(cfg.steps > 0 || cfg.epochs > 0 ? todo : 0, "train", cfg.progress && writer);
  Timer session;
  auto checkpoint = [&] {
    s.state.elapsed_s += session.seconds();
    session.reset();
    s.state.loader = s.loader->state();
    if (writer) save_checkpoint(s.path("checkpoint.h5"), *model_, ema_, s.adam, s.state, cfg.resolved);
  };
  // A copy of the checkpoint just written, under its step: what a samples-seen study evaluates.
  auto keep_checkpoint = [&](int64_t step) {
    if (!writer) return;
    make_dirs(s.path("checkpoints"));
    const std::string kept = s.path(cat("checkpoints/step-", step, ".h5"));
    const std::string tmp = kept + ".tmp";
    std::filesystem::copy_file(s.path("checkpoint.h5"), tmp, std::filesystem::copy_options::overwrite_existing);
    std::filesystem::rename(tmp, kept);
  };
  double train_seconds = 0;
  int64_t session_samples = 0;
  TrainResult result;
  ValMetrics last_val;
  bool last_line_at_end = false;
  double comm_seconds = 0;  // in collectives since the last metrics line (MPI), over comm_steps steps
  double exchange_seconds = 0;  // of those, in the gradient exchange itself
  int64_t comm_steps = 0;
  while (s.state.step < s.end_step) {
    // Rank 0's clock and signals decide for every rank, so that all stop at the same step.
    int stop = g_interrupted || (cfg.time_limit_s > 0 && s.state.elapsed_s + session.seconds() >= cfg.time_limit_s);
    if (distributed) dist::broadcast(&stop, sizeof stop, 0);
    if (stop || (stop_after > 0 && s.state.step - start_step >= stop_after)) {
      result.interrupted = true;
      break;
    }
    data::SceneBatch batch;  // this rank's part of the batch
    if (!s.loader->next(batch)) continue;  // the epoch ended: the next call starts the next one
    Timer step_timer;
    const int64_t step = s.state.step;
    const int64_t B = cfg.batch_size;
    dist::take_comm_seconds();
    const StepResult res = s.step->run(batch, int(B), cfg.seed, step);
    comm_seconds += dist::take_comm_seconds(), exchange_seconds += s.step->exchange_seconds(), ++comm_steps;
    const double loss = res.loss;
    const double lr = learning_rate(cfg.optim, step, s.total_steps);
    if (!res.non_finite.empty()) {
      if (cfg.nan_policy == "stop")
        fail("train: step ", step, ": non-finite ", res.non_finite, " (set nan_policy = \"skip\" to skip such steps)");
      ++s.state.skipped;
    } else {
      const double norm = clip_grad_norm(store.grads(), cfg.optim.grad_clip);
      s.adam.step(store.values(), store.grads(), lr, cfg.optim);
      ema_update(ema_, store.values(), ema_decay(cfg.optim, step));
      RunningSums& r = s.state.running;
      r.loss += loss, r.l1 += res.l1, r.continuity += res.continuity, r.bce += res.bce, r.accuracy += res.accuracy;
      r.grad_norm += norm;
      ++r.count;
    }
    ++s.state.step;
    s.state.samples += B;
    session_samples += B;
    train_seconds += step_timer.seconds();
    const double sps = double(session_samples) / std::max(1e-9, train_seconds);
    bar.advance(1, cat("loss ", std::to_string(loss).substr(0, 6), " lr ", lr, " ", int(sps), " samples/s"));

    const bool at_end = s.state.step == s.end_step;
    if (s.state.step % cfg.log_every == 0 || at_end) {
      const RunningSums& r = s.state.running;
      const double n = double(std::max<int64_t>(1, r.count));
      json line = {{"step", s.state.step},          {"epoch", s.loader->state().epoch},  {"lr", lr},
                   {"train_loss", r.loss / n},     {"train_l1", r.l1 / n},             {"train_continuity", r.continuity / n},
                   {"train_bce", r.bce / n},       {"train_accuracy", r.accuracy / n}, {"grad_norm", r.grad_norm / n},
                   {"skipped", s.state.skipped},   {"samples", s.state.samples},       {"samples_per_s", sps}};
      if (distributed) {
        const double steps = double(std::max<int64_t>(1, comm_steps));
        line["ranks"] = dist::world().size, line["comm_s_per_step"] = comm_seconds / steps;
        line["exchange_s_per_step"] = exchange_seconds / steps;
      }
      comm_seconds = 0, exchange_seconds = 0, comm_steps = 0;
      if (writer && (s.state.step % cfg.val_every == 0 || at_end)) {
        last_val = run_validation();
        line.update(val_json(last_val));
      }
      if (writer) metrics << line.dump() << "\n" << std::flush;
      s.state.running = RunningSums{};
      last_line_at_end = at_end;
    }
    if (s.state.step % cfg.checkpoint_every == 0 || at_end) checkpoint();
    if (cfg.keep_every > 0 && s.state.step % cfg.keep_every == 0) {
      if (s.state.step % cfg.checkpoint_every != 0 && !at_end) checkpoint();
      keep_checkpoint(s.state.step);
    }
  }
  bar.finish();
  std::signal(SIGINT, previous);
  if (result.interrupted || !last_line_at_end) {
    // Stopped early (SIGINT, time limit): a last checkpoint, and validation of where we are.
    checkpoint();
    if (result.interrupted && writer) last_val = run_validation();
  }
  if (writer) {
    metrics.close();
    plot_metrics(s.path("metrics.jsonl"), s.path("loss_curve.svg"));
  }
  result.steps = s.state.step;
  result.seconds = train_seconds;
  result.samples_per_s = double(session_samples) / std::max(1e-9, train_seconds);
  result.final_val = last_val;
  return result;
}

}  // namespace tddm::train
