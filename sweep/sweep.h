// tddm sweep: a grid of training configs (the product of KEY=V1,V2,... grids, or a list of preset
// files) times S training seeds, each trained, exported and simulated closed loop on the given
// splits, with one ledger line per finished (cell, seed). Sampler keys (inference.*) never start a
// training of their own: cells that differ only in them share one trained model per seed and are
// only re-evaluated. A rerun skips every (cell, seed) whose line is in the ledger; a killed training
// resumes from its checkpoint.
#pragma once
#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace tddm::sweep {

// Bump whenever training or evaluation code changes the numbers it produces: ledger lines of another
// version are kept but never pooled with this one's, and are not skipped (the cell runs again).
// 2: each training sample draws its augmentation from its own stream (data/loader.h), so that a rank
// decodes only its part of a batch under MPI.
// 3: attention on register tiles with a recomputed softmax, and the small GEMMs of linear layers on
// register tiles (issue 22): the same math, rounded differently; on AVX-512 CPUs where OpenBLAS has
// only AVX2 kernels (an AVX-512 EPYC with Debian 12's 0.3.21), Eigen's products instead of OpenBLAS's.
inline constexpr const char* kNumericsVersion = "3";

// One KEY=V1,V2,... grid: the values are JSON (a bare word that is not JSON is a string).
struct Grid {
  std::string key;
  std::vector<std::string> values;
};
Grid parse_grid(const std::string& text);

// One point of the sweep: the config file it starts from and the key=value overrides laid over it.
struct Cell {
  std::string name;                   // "KEY=V,KEY2=V2" or the preset's file stem (with its grid values)
  std::string config;                 // the base file or the preset
  std::vector<std::string> overrides;  // grid values, in grid order
  std::vector<std::string> training_overrides() const;  // without inference.*
  std::vector<std::string> sampler_overrides() const;   // only inference.*
};
// The product of the grids over each preset (or over the base config when there are none), in
// preset-major, then grid order; the last grid varies fastest.
std::vector<Cell> make_cells(const std::string& base_config, const std::vector<std::string>& presets,
                             const std::vector<Grid>& grids);

// What a cell is evaluated on: split names (resolved in splits_dir as NAME/scenarios.h5, the folders
// `tddm split --name NAME --out DIR/NAME` writes) or scenario files.
struct EvalTarget {
  std::string name, file;
  size_t scenarios = 0;  // read once here, so a bad file stops the sweep before any training
};
std::vector<EvalTarget> resolve_eval_targets(const std::vector<std::string>& items, const std::string& splits_dir);

struct SweepOptions {
  std::string base_config;
  std::vector<std::string> presets;
  std::vector<Grid> grids;
  int seeds = 1;
  std::vector<std::string> eval;  // split names or files
  std::string splits_dir = "runs/baselines/splits";
  std::vector<std::string> modes = {"nr"};
  std::string out;
  std::string baseline;  // cell name for paired differences ("" = the first cell)
  int jobs = 0;          // simulation workers (0 = all cores)
  int threads = 0;       // training threads (0 = the config's)
  int only_cell = -1;    // run only this cell index (one cell per cluster job); -1 = all
  bool dry_run = false;  // list the cells and the projection, run nothing
  bool progress = true;
  int64_t stop_after_steps = 0;  // tests: end each training after N steps as a kill would (0 = off)
};

// Runs (or continues) the sweep in options.out: DIR/runs/<training hash>/ (run folders and model
// folders), DIR/evals/... (per-scenario results), DIR/ledger.jsonl, then DIR/results.md and
// DIR/plot.svg from the whole ledger. Returns the number of (cell, seed) lines it appended.
int run_sweep(const SweepOptions& options);

// The hash of a resolved training config with its seed (what decides whether two cells share one
// trained model): FNV-1a 64 of the config's JSON without the keys that do not change its numbers
// ('out', 'threads', 'time_limit_s') and without 'inference', as 16 hex digits.
std::string training_hash(const nlohmann::json& resolved);
std::string fnv1a_hex(const std::string& text);

// The ledger: one JSON object per line; a torn last line (a killed write) is skipped with a warning.
std::vector<nlohmann::json> read_ledger(const std::string& path);
void append_ledger(const std::string& path, const nlohmann::json& line);

// results.md and plot.svg of a ledger's lines of this numerics version.
void write_report(const std::vector<nlohmann::json>& ledger, const std::vector<Cell>& cells,
                  const std::string& baseline, const std::string& dir);

}  // namespace tddm::sweep
