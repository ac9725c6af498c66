// The fixed benchmark splits (val14, test14-random, test14-hard, dev, dev2): a split spec
// (experiments/splits/<name>.json) names a seed, the scenario types, how many scenarios to keep per
// type and how to choose them; build_split regenerates exactly those scenarios through the world
// generator, whatever the job count.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace tddm::world {

struct SplitSpec {
  std::string name;
  uint64_t seed = 0;
  int per_type = 20;       // scenarios kept per type
  int pool_per_type = 20;  // scenarios generated per type (> per_type: select the hardest)
  std::string selection;   // "all" or "lowest_pdm_closed_nr"
  std::vector<int> types;  // indices into data::kScenarioTypes
};

// Reads and checks a spec; errors name the file and the key.
SplitSpec read_split_spec(const std::string& path);

// Generator index of attempt k of type slot t: a scenario's seed and id follow from (seed, index).
int64_t split_index(int type_slot, int64_t k);

// Generates the spec's pool, keeps per type all of it or the per_type scenarios with the lowest
// PDM-Closed NR scores (ties: generation order), and writes out_dir/scenarios.h5 and
// out_dir/split.json (the manifest it returns: ids, types, generator indices, scores, timings).
// spec_path is recorded in the manifest. The pool file is written in out_dir and removed.
nlohmann::json build_split(const SplitSpec& spec, const std::string& spec_path, const std::string& out_dir, int jobs);

}  // namespace tddm::world
