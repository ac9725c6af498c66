#include "data/scenes_from_scenarios.h"

#include <algorithm>
#include <vector>

#include "data/features.h"
#include "data/scenario_io.h"
#include "util/error.h"
#include "util/parallel.h"
#include "util/progress.h"
#include "util/threads.h"

namespace tddm::data {

ScenesWritten write_scenes_from_scenarios(const std::string& scenarios, const std::string& out,
                                          const ScenesFromScenariosOptions& o) {
  TDDM_CHECK(o.every >= 1, "--every must be >= 1, got ", o.every);
  const ScenarioFile file(scenarios);
  SceneWriteOptions write = o.write;
  write.threads = o.threads;
  SceneDatasetWriter writer(out, write);
  const int64_t n = int64_t(file.size());
  const int threads = o.threads > 0 ? o.threads : num_threads();
  const int64_t block = std::max(1, threads) * 2;
  Progress progress(n, "scenes", o.progress);
  for (int64_t begin = 0; begin < n; begin += block) {
    const int64_t end = std::min(n, begin + block);
    std::vector<std::vector<SceneSample>> samples(size_t(end - begin));
    parallel_for_ordered(end - begin, threads, [&](int64_t j) {
      const Scenario s = file.read(size_t(begin + j));
      for (int64_t f : sample_frames(s, o.every)) samples[size_t(j)].push_back(scene_from_log(s, f));
      progress.advance(1);
    });
    for (auto& per_scenario : samples)
      for (auto& sample : per_scenario) writer.add(sample);
  }
  writer.close();
  progress.finish(cat(writer.count(), " samples"));
  return {n, writer.count()};
}

}  // namespace tddm::data
