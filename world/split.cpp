#include "world/split.h"

#include <algorithm>
#include <filesystem>
#include <memory>

#include "data/scenario_io.h"
#include "data/scenario_types.h"
#include "sim/evaluate.h"
#include "util/config.h"
#include "util/error.h"
#include "util/files.h"
#include "util/parallel.h"
#include "util/progress.h"
#include "util/threads.h"
#include "world/generate.h"

namespace tddm::world {

using nlohmann::json;

SplitSpec read_split_spec(const std::string& path) {
  const json j = load_json_file(path);
  const json defaults = {{"name", ""},          {"description", ""}, {"seed", 0},    {"per_type", 20},
                         {"pool_per_type", 20}, {"selection", "all"}, {"types", json::array()}};
  const json c = resolve_config(defaults, j, path);
  SplitSpec s;
  s.name = c["name"].get<std::string>();
  s.seed = c["seed"].get<uint64_t>();
  s.per_type = c["per_type"].get<int>();
  s.pool_per_type = c["pool_per_type"].get<int>();
  s.selection = c["selection"].get<std::string>();
  std::vector<std::string> names = c["types"].get<std::vector<std::string>>();
  if (names.empty()) names.assign(data::kScenarioTypes.begin(), data::kScenarioTypes.end());
  s.types = parse_types(names);
  TDDM_CHECK(s.seed != 0, path, ": key 'seed' must be set (non-zero)");
  TDDM_CHECK(s.per_type >= 1 && s.pool_per_type >= s.per_type, path, ": need 1 <= per_type <= pool_per_type");
  TDDM_CHECK(s.selection == "all" || s.selection == "lowest_pdm_closed_nr", path, ": key 'selection' must be 'all' or "
             "'lowest_pdm_closed_nr', got '", s.selection, "'");
  TDDM_CHECK(s.selection != "all" || s.pool_per_type == s.per_type, path, ": selection 'all' keeps the whole pool, so "
             "pool_per_type must equal per_type");
  return s;
}

int64_t split_index(int type_slot, int64_t k) { return int64_t(type_slot) * 100000 + k; }

namespace {

struct PoolEntry {
  int type_slot = 0;
  int64_t k = 0;
  std::string id;
};

// Generates pool_per_type accepted scenarios of every type into `pool_path`, in rounds: each round
// asks for the missing count of every type at the next attempt indices, generates them in parallel
// and keeps, per type, the accepted ones in index order. The pool is the same for any job count.
std::vector<PoolEntry> generate_pool(const SplitSpec& spec, const std::string& pool_path, int jobs) {
  const int n_types = int(spec.types.size());
  std::vector<int> have(size_t(n_types), 0);
  std::vector<int64_t> next_k(size_t(n_types), 0);
  std::vector<PoolEntry> entries;
  data::ScenarioWriter writer(pool_path);
  writer.set_world_version(kWorldVersion);
  Progress progress(int64_t(n_types) * spec.pool_per_type, cat("generate ", spec.name));
  for (int round = 0; round < 8; ++round) {
    std::vector<PoolEntry> batch;
    for (int t = 0; t < n_types; ++t)
      for (int i = have[size_t(t)]; i < spec.pool_per_type; ++i) {
        const int64_t k = next_k[size_t(t)]++;
        const int64_t index = split_index(t, k);
        batch.push_back({t, k, scenario_id(spec.seed, index)});
      }
    if (batch.empty()) break;
    // Blocks of a few per thread keep memory bounded; results are written in batch order.
    const size_t block = size_t(std::max(1, jobs)) * 4;
    for (size_t begin = 0; begin < batch.size(); begin += block) {
      const size_t end = std::min(batch.size(), begin + block);
      std::vector<GeneratedScenario> made(end - begin);
      parallel_for_ordered(int64_t(end - begin), std::max(1, jobs), [&](int64_t j) {
        const PoolEntry& e = batch[begin + size_t(j)];
        try {
          made[size_t(j)] = generate_scenario(scenario_seed(spec.seed, split_index(e.type_slot, e.k)),
                                                     spec.types[size_t(e.type_slot)], e.id);
        } catch (const std::exception& ex) {
          fail("split '", spec.name, "': scenario ", e.id, ": ", ex.what());
        }
      });
      for (size_t i = begin; i < end; ++i) {
        const PoolEntry& e = batch[i];
        if (!made[i - begin].ok || have[size_t(e.type_slot)] >= spec.pool_per_type) continue;
        writer.add(made[i - begin].scenario);
        entries.push_back(e);
        ++have[size_t(e.type_slot)];
        progress.advance(1);
      }
    }
  }
  writer.close();
  progress.finish();
  for (int t = 0; t < n_types; ++t)
    TDDM_CHECK(have[size_t(t)] == spec.pool_per_type, "split '", spec.name, "': only ", have[size_t(t)], " of ",
               spec.pool_per_type, " scenarios of type ", data::kScenarioTypes[size_t(spec.types[size_t(t)])],
               " passed the generator's checks after ", next_k[size_t(t)], " attempts");
  return entries;
}

// Per type, the pool positions kept: all, or the per_type lowest PDM-Closed NR scores (ties: index order).
std::vector<size_t> select_kept(const SplitSpec& spec, const std::vector<PoolEntry>& pool, const std::vector<double>& score) {
  std::vector<size_t> keep;
  for (int t = 0; t < int(spec.types.size()); ++t) {
    std::vector<size_t> of_type;
    for (size_t i = 0; i < pool.size(); ++i)
      if (pool[i].type_slot == t) of_type.push_back(i);
    std::stable_sort(of_type.begin(), of_type.end(), [&](size_t x, size_t y) { return score[x] < score[y]; });
    of_type.resize(size_t(spec.per_type));
    std::sort(of_type.begin(), of_type.end());
    keep.insert(keep.end(), of_type.begin(), of_type.end());
  }
  return keep;
}

}  // namespace

json build_split(const SplitSpec& spec, const std::string& spec_path, const std::string& out_dir, int jobs) {
  jobs = std::max(1, jobs);
  make_dirs(out_dir);
  Timer timer;
  const std::string pool_path = out_dir + "/pool.h5";
  const std::vector<PoolEntry> pool = generate_pool(spec, pool_path, jobs);
  const double generate_seconds = timer.seconds();

  std::vector<double> pdm_score(pool.size(), -1.0);
  double evaluate_seconds = 0;
  auto pool_file_owner = std::make_unique<data::ScenarioFile>(pool_path);
  const data::ScenarioFile& pool_file = *pool_file_owner;
  if (spec.selection == "lowest_pdm_closed_nr") {
    Timer eval_timer;
    std::vector<size_t> all(pool.size());
    for (size_t i = 0; i < all.size(); ++i) all[i] = i;
    sim::EvaluationOptions options;
    options.jobs = jobs;
    const auto results = sim::evaluate_planner(pool_file, all, "pdm-closed", {}, options);
    for (size_t i = 0; i < results.size(); ++i) pdm_score[i] = results[i].metrics.score;
    evaluate_seconds = eval_timer.seconds();
  }
  const std::vector<size_t> keep = select_kept(spec, pool, pdm_score);

  data::ScenarioWriter writer(out_dir + "/scenarios.h5");
  writer.set_world_version(pool_file.world_version());
  json manifest = {{"world_version", pool_file.world_version()},
                   {"name", spec.name},
                   {"seed", spec.seed},
                   {"per_type", spec.per_type},
                   {"pool_per_type", spec.pool_per_type},
                   {"selection", spec.selection},
                   {"spec", spec_path},
                   {"generate_seconds", generate_seconds},
                   {"evaluate_seconds", evaluate_seconds}};
  json scenarios = json::array();
  for (size_t i : keep) {
    writer.add(pool_file.read(i));
    json e = {{"id", pool[i].id}, {"type", data::kScenarioTypes[size_t(spec.types[size_t(pool[i].type_slot)])]},
              {"generator_index", split_index(pool[i].type_slot, pool[i].k)}};
    if (pdm_score[i] >= 0) e["pdm_closed_nr_score"] = pdm_score[i];
    scenarios.push_back(e);
  }
  writer.close();
  manifest["scenarios"] = scenarios;
  if (spec.selection != "all") {
    // The whole pool's scores, so that the selection can be checked without regenerating it.
    double pool_mean = 0, kept_mean = 0;
    json scored = json::array();
    for (size_t i = 0; i < pool.size(); ++i) {
      pool_mean += pdm_score[i];
      scored.push_back({{"id", pool[i].id}, {"pdm_closed_nr_score", pdm_score[i]}});
    }
    for (size_t i : keep) kept_mean += pdm_score[i];
    manifest["pdm_closed_nr_pool_mean"] = 100.0 * pool_mean / double(pool.size());
    manifest["pdm_closed_nr_kept_mean"] = 100.0 * kept_mean / double(keep.size());
    manifest["pool"] = scored;
  }
  write_text_atomic(out_dir + "/split.json", manifest.dump(2) + "\n");
  pool_file_owner.reset();
  std::filesystem::remove(pool_path);
  return manifest;
}

}  // namespace tddm::world
