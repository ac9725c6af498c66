#include "train/prepare.h"

#include <cstdio>
#include <filesystem>

#include "data/anchors.h"
#include "data/stats.h"
#include "util/error.h"
#include "util/files.h"
#include "world/generate.h"

namespace tddm::train {

namespace fs = std::filesystem;

std::string generated_scenes(const std::string& cache, int64_t count, uint64_t seed) {
  const fs::path dir = fs::path(cache) / cat("world-", seed, "-", count);
  const std::string scenes = (dir / "scenes.h5").string();
  if (file_exists(scenes)) return scenes;
  std::fprintf(stderr, "generating %lld scenarios (seed %llu) into %s\n", (long long)count, (unsigned long long)seed,
               dir.string().c_str());
  world::GenerateOptions g;
  g.out_dir = dir.string();
  g.count = count;
  g.seed = seed;
  world::generate_dataset(g);
  return scenes;
}

namespace {

std::string prepare_anchors(const TrainConfig& c, const RunData& d, const fs::path& base) {
  const std::string path = (base / cat("anchors-k", c.model.decoder.anchors, "-seed", c.data.anchor_seed, ".h5")).string();
  if (file_exists(path)) return path;
  std::fprintf(stderr, "building %d anchors from %s\n", c.model.decoder.anchors, d.train[0].c_str());
  const data::NormStats stats =
      d.stats == "diffusion_planner" ? data::NormStats::diffusion_planner() : data::NormStats::load(d.stats);
  data::KMeansOptions km;
  km.k = c.model.decoder.anchors;
  km.seed = c.data.anchor_seed;
  const data::Anchors a = data::build_anchors(d.train, stats, km);
  a.save(path);
  data::draw_anchors(a, fs::path(path).replace_extension(".svg").string());
  return path;
}

}  // namespace

RunData prepare_run_data(const TrainConfig& c) {
  RunData d;
  d.train = c.data.train;
  d.val = c.data.val;
  if (d.train.empty()) d.train = {generated_scenes(c.data.cache, c.data.generate_scenarios, c.data.generate_seed)};
  if (d.val.empty() && c.data.generate_val_scenarios > 0)
    d.val = {generated_scenes(c.data.cache, c.data.generate_val_scenarios, c.data.generate_val_seed)};
  // Statistics and anchors live beside generated scenes, or in the cache for the user's own files.
  const fs::path base = c.data.train.empty() ? fs::path(d.train[0]).parent_path()
                                             : fs::path(c.data.cache) / fs::path(d.train[0]).stem();
  make_dirs(base.string());
  d.stats = c.data.stats;
  // Fine-tuning keeps the normalization and anchors the weights were trained with, unless given.
  if (!c.init.empty() && d.stats.empty()) d.stats = (fs::path(c.init) / "stats.json").string();
  if (!c.init.empty() && c.data.anchors.empty()) d.anchors = (fs::path(c.init) / "anchors.h5").string();
  if (d.stats.empty()) {
    d.stats = (base / "stats.json").string();
    if (!file_exists(d.stats)) {
      std::fprintf(stderr, "computing statistics of %s\n", d.train[0].c_str());
      data::compute_stats(d.train).save(d.stats);
    }
  }
  if (d.anchors.empty()) d.anchors = c.data.anchors;
  if (d.anchors.empty()) d.anchors = prepare_anchors(c, d, base);
  return d;
}

}  // namespace tddm::train
