// Checkpoints: everything needed to continue a run with exactly the numbers an uninterrupted run gives
// (weights, EMA, AdamW moments and step, the loader's position in its epoch order, counters). The
// per-step random streams are derived from (seed, step), so the step is their whole state.
// One HDF5 file written atomically (temp + rename).
#pragma once
#include <string>
#include <vector>

#include "data/loader.h"
#include "nn/model.h"
#include "train/optimizer.h"

namespace tddm::train {

// Sums of the training terms since the last metrics line, and their count, kept in the checkpoint so
// that a resumed run writes the same averages.
struct RunningSums {
  double loss = 0, l1 = 0, continuity = 0, bce = 0, accuracy = 0, grad_norm = 0;
  int64_t count = 0;

  // The checkpoint's dataset 'running' holds the six sums in this order.
  std::vector<double> sums() const { return {loss, l1, continuity, bce, accuracy, grad_norm}; }
  void set_sums(const std::vector<double>& v) { loss = v[0], l1 = v[1], continuity = v[2], bce = v[3], accuracy = v[4], grad_norm = v[5]; }
};

struct TrainState {
  int64_t step = 0;     // optimizer steps done
  int64_t samples = 0;  // samples consumed
  int64_t skipped = 0;  // steps skipped for non-finite values (nan_policy = skip)
  double elapsed_s = 0; // wall-clock time spent training before this session
  data::LoaderState loader;
  RunningSums running;
};

void save_checkpoint(const std::string& path, const nn::TddmModel& model, const std::vector<float>& ema, AdamW& adam,
                     const TrainState& state, const json& config);
// Loads into model, ema, adam and state; the parameter layout must match by name and shape.
void load_checkpoint(const std::string& path, nn::TddmModel& model, std::vector<float>& ema, AdamW& adam, TrainState& state);
// The resolved config stored in a checkpoint.
json checkpoint_config(const std::string& path);

}  // namespace tddm::train
