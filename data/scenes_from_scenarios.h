// `tddm scenes`: a scene-tensor dataset from a scenarios file, the feature builder run over logged
// snapshots (frames 20, 20 + every, ... that have 8 s of future).
#pragma once
#include <cstdint>
#include <string>

#include "data/scene_dataset.h"

namespace tddm::data {

struct ScenesFromScenariosOptions {
  int every = 1;            // one sample every K frames
  int threads = 0;          // feature-building threads (0 = all cores); the file does not depend on it
  SceneWriteOptions write;  // chunking and compression
  bool progress = true;     // a progress bar on stderr
};

struct ScenesWritten {
  int64_t scenarios = 0, samples = 0;
};

// Scenarios are read and featurized a block at a time in parallel and written in file order. `out`
// appears only when complete (the writer's temporary-and-rename).
ScenesWritten write_scenes_from_scenarios(const std::string& scenarios, const std::string& out,
                                          const ScenesFromScenariosOptions& o = {});

}  // namespace tddm::data
