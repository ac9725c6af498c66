// Generating scenarios: one scenario of a type (retrying fresh attempts until the log shows its type
// and the expert's drive passes the simulator's rules), and whole datasets written as scenarios.h5 +
// scenes.h5, in parallel and deterministic for a seed whatever the thread count.
#pragma once
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "data/scenario.h"

namespace tddm::world {

// The world's version: every generated scenario file, split and results table records it. Bump it with
// any change to what the generator makes from a seed (the benchmark splits are rebuilt from seeds, so
// such a change moves every table measured on them); a build makes only the current version.
inline constexpr const char* kWorldVersion = "1";

// What one generated scenario looked like (for the summary).
struct ScenarioStats {
  int type = -1;
  int attempts = 0;            // attempts made (1 = first try accepted)
  int rejected_type = 0;       // attempts whose log did not show the type (or whose layout failed)
  int rejected_expert = 0;     // attempts whose expert log failed the metrics / contact checks
  std::vector<std::string> reasons;
  double mean_speed = 0;       // ego, over the simulated window
  int agents = 0;              // dynamic agents present in the simulated window
  int lanes = 0;
  int lane_changes = 0;
  int agent_overlaps = 0;      // frames x pairs of touching non-ego agents (a quality figure)
  double log_score = 0;        // the expert log's CLS score (log replay, non-reactive)
};

struct GeneratedScenario {
  data::Scenario scenario;
  ScenarioStats stats;
  bool ok = false;  // false: every attempt was rejected (the scenario is then left out)
};

// Seed of scenario `index` of a run seeded `seed`.
uint64_t scenario_seed(uint64_t seed, int64_t index);
// Scenario id: "<seed>-<index>" with the index zero-padded, unique within and across runs.
std::string scenario_id(uint64_t seed, int64_t index);

// One scenario of type `type` (index into data::kScenarioTypes).
GeneratedScenario generate_scenario(uint64_t scenario_seed, int type, const std::string& id, int max_attempts = 16);

// Why the expert log of a finished scenario is unfit as a training target ("" if fit): a contact
// with anyone, a corner off the drivable area, a comfort bound, a failed multiplier of the
// non-reactive log replay.
std::string expert_log_problem(const data::Scenario& s, double* score = nullptr);

// The most scenarios one call writes: 10 million (about 11 TB with scene tensors at 1.1 MB each).
// A count parsed from a typo (20 digits) is an error, not a run that never ends.
constexpr int64_t kMaxGeneratedScenarios = 10'000'000;

struct GenerateOptions {
  std::string out_dir;
  int64_t count = 0;                 // at most kMaxGeneratedScenarios
  uint64_t seed = 1;
  std::vector<int> types;      // empty: all 14, spread evenly
  int jobs = 0;                // 0: all cores
  bool scenes = true;          // also write scenes.h5
  int scene_every = 5;         // a scene sample every 5 frames (0.5 s)
  bool progress = true;
};

struct GenerateReport {
  std::vector<ScenarioStats> stats;  // per written scenario, in file order
  int64_t failed = 0;                // scenarios left out (every attempt rejected)
  int64_t scenes = 0;
  double seconds = 0;
};

GenerateReport generate_dataset(const GenerateOptions& opt);

// Type names accepted by --types: nuPlan's names; returns indices, throws naming an unknown one.
std::vector<int> parse_types(const std::vector<std::string>& names);

// Per-type table: count, mean ego speed, agents, lanes, lane changes (and rejection rates when the
// stats carry them).
std::string summary_table(const std::vector<ScenarioStats>& stats, bool with_rejections);
// Stats of scenarios read back from a file (no rejection figures).
ScenarioStats stats_of(const data::Scenario& s);

}  // namespace tddm::world
