// The training loader: scene-tensor files -> normalized batches, built by background workers.
//
//   LoaderOptions o;  o.files = {"train.h5"};  o.stats = NormStats::load("stats.json");
//   Loader loader(o);
//   SceneBatch b;
//   while (loader.next(b)) { ... }      // one epoch; the next call starts the next epoch
//   LoaderState st = loader.state();    // save with the checkpoint; loader.restore(st) resumes exactly
//
// Determinism: the epoch order is a function of (seed, epoch) and each sample's augmentation stream of
// (augment_seed, epoch, batch index, position in the batch), so batches are identical whatever the
// number of workers and however fast they run, and a part of a batch (part_begin/part_end: one
// rank's share under MPI) holds exactly those samples of the whole batch, decoding only its chunks.
//
// Shuffling is chunk-aware: samples are stored in compressed chunks of 64-256, and decoding a chunk
// per sample would cost ~64x. An epoch permutes the chunks, takes them `shuffle_window` at a time and
// permutes the samples inside each window; each chunk is decoded once per epoch (cached until every
// batch that needs it is built). shuffle_window = 0 draws one permutation over all samples (exact,
// but each batch then decodes ~batch_size chunks). Memory: about shuffle_window + 2 decoded chunks
// (10 MB each at 64 samples) plus `prefetch` batches.
#pragma once
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "data/augment.h"
#include "data/scene_dataset.h"
#include "data/stats.h"

namespace tddm::data {

// One batch. Every float key of section 1 as one row-major [B, ...key shape] vector, normalized with
// the loader's statistics (padding rows exactly zero), bool keys as 0/1 floats; neighbor_agents_future
// has its x, y normalized by the trajectory rule (heading in radians). ego_future_traj is the target
// [B, 80, 4] (x, y, cos, sin) normalized by TDDM's rule; ego_agent_future stays raw (metres, radians).
struct SceneBatch {
  int size = 0;
  std::vector<float> ego_current_state, ego_agent_past, neighbor_agents_past, neighbor_agents_future, static_objects,
      lanes, lanes_speed_limit, lanes_has_speed_limit, route_lanes, route_lanes_speed_limit,
      route_lanes_has_speed_limit;
  std::vector<float> ego_future_traj;   // [B, 80, 4] normalized
  std::vector<float> ego_agent_future;  // [B, 80, 3] raw
  std::vector<std::string> scenario_id, scenario_type;
  std::vector<int64_t> frame_index;
  std::vector<int64_t> index;           // dataset index (over all files, in file order)
  std::vector<uint8_t> augmented;       // 1 where the state perturbation was applied

  // The vector of a section-1 key (ego_agent_future = the raw one), nullptr for unknown names.
  std::vector<float>* key(const std::string& name);
  const std::vector<float>* key(const std::string& name) const;
};

struct LoaderOptions {
  std::vector<std::string> files;
  int batch_size = 64;
  uint64_t seed = 0;
  bool shuffle = true;
  bool drop_last = true;
  int workers = 2;       // background threads; 0 builds batches in next() itself
  int prefetch = 4;      // batches built ahead of the consumer
  int shuffle_window = 16;
  std::vector<std::string> scenario_types;  // keep only these types (empty: all)
  AugmentOptions augment;                   // augment.enabled switches it on
  uint64_t augment_seed = 1;
  NormStats stats = NormStats::diffusion_planner();
  InputRules input_rules;                   // the model's (nn ModelConfig::input_rules())
  ChunkReadMode read_mode = ChunkReadMode::Raw;
  // Only positions [part_begin, part_end) of every batch are built (part_end -1: to its end); epoch
  // order, batch count and augmentation stay those of the whole batches.
  int part_begin = 0, part_end = -1;
};

struct LoaderState {
  int64_t epoch = 0;
  int64_t position = 0;  // batches of this epoch already returned
};

class Loader {
 public:
  explicit Loader(LoaderOptions opt);
  ~Loader();
  Loader(const Loader&) = delete;
  Loader& operator=(const Loader&) = delete;

  int64_t num_samples() const;        // after the scenario-type filter
  int64_t batches_per_epoch() const;
  const LoaderOptions& options() const;
  // The kept dataset indices, in file order.
  const std::vector<int64_t>& indices() const;

  // The next batch of the current epoch; false (out untouched) once the epoch is over, after which
  // the next call starts the following epoch. Throws a worker's error (one line naming file, key and
  // sample).
  bool next(SceneBatch& out);
  LoaderState state() const;
  void restore(const LoaderState& s);
  // The epoch's sample order (dataset indices); batch b is entries [b B, (b + 1) B).
  std::vector<int64_t> epoch_order(int64_t epoch) const;

  // These samples as one batch, now, without augmentation (validation, evaluation). Thread-safe.
  SceneBatch get(const std::vector<int64_t>& indices) const;

  // Chunk decoding time so far over all files and threads, and the part inside HDF5's lock.
  SceneDataset::Timing decode_timing() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tddm::data
