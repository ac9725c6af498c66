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
  make_dirs(base.string());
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

std::string derived_files_dir(const std::string& cache, const std::vector<std::string>& train) {
  TDDM_CHECK(!train.empty(), "training config: no training files ('data.train')");
  // FNV-1a over each file's absolute path and size: two training sets whose first files share a
  // name (every converter writes scenes.h5) must not share statistics and anchors, and a file
  // rewritten with other content at the same path gets fresh ones.
  uint64_t h = 1469598103934665603ull;
  auto mix = [&h](const std::string& bytes) {
    for (unsigned char ch : bytes) h = (h ^ ch) * 1099511628211ull;
    h = (h ^ 0xff) * 1099511628211ull;  // separator, so ["ab", "c"] differs from ["a", "bc"]
  };
  for (const auto& f : train) {
    std::error_code ec;
    const fs::path abs = fs::absolute(f, ec);
    mix(ec ? f : abs.lexically_normal().string());
    const auto size = fs::file_size(f, ec);
    mix(ec ? std::string("?") : std::to_string(size));
  }
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", (unsigned long long)h);
  const fs::path first(train[0]);
  return (fs::path(cache) / cat(first.parent_path().filename().string(), "-", first.stem().string(), "-",
                               std::string(hex, 8)))
      .string();
}

RunData prepare_run_data(const TrainConfig& c) {
  RunData d;
  d.train = c.data.train;
  d.val = c.data.val;
  if (d.train.empty()) d.train = {generated_scenes(c.data.cache, c.data.generate_scenarios, c.data.generate_seed)};
  if (d.val.empty() && c.data.generate_val_scenarios > 0)
    d.val = {generated_scenes(c.data.cache, c.data.generate_val_scenarios, c.data.generate_val_seed)};
  // Statistics and anchors live beside generated scenes, or in the cache for the user's own files.
  const fs::path base = c.data.train.empty() ? fs::path(d.train[0]).parent_path()
                                             : fs::path(derived_files_dir(c.data.cache, d.train));
  // The folder is made only when a file goes into it: a run that fails on its inputs leaves none.
  d.stats = c.data.stats;
  // Fine-tuning keeps the normalization and anchors the weights were trained with, unless given.
  if (!c.init.empty() && d.stats.empty()) d.stats = (fs::path(c.init) / "stats.json").string();
  if (!c.init.empty() && c.data.anchors.empty()) d.anchors = (fs::path(c.init) / "anchors.h5").string();
  if (d.stats.empty()) {
    d.stats = (base / "stats.json").string();
    if (!file_exists(d.stats)) {
      std::fprintf(stderr, "computing statistics of %s\n", d.train[0].c_str());
      make_dirs(base.string());
      data::compute_stats(d.train).save(d.stats);
    }
  }
  if (d.anchors.empty()) d.anchors = c.data.anchors;
  if (d.anchors.empty()) d.anchors = prepare_anchors(c, d, base);
  return d;
}

}  // namespace tddm::train
