// Normalization statistics (docs/scene-tensors.md): per input key a mean and a std per column of the last
// axis, and the trajectory statistics (x, y, cos h, sin h) of TDDM's rule: x z-scored, y divided by
// the same std as x (mean 0), cos and sin as they are. The JSON schema is in docs/scene-tensors.md.
//
//   NormStats st = NormStats::load("stats.json");       // or NormStats::diffusion_planner()
//   st.normalize(sample);                                // inputs, in place; padding rows stay zero
//   st.normalize_trajectory(xyh, 80, out);               // (x, y, heading) -> (x, y, cos, sin), normalized
#pragma once
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "data/scene.h"
#include "util/config.h"

namespace tddm::data {

struct ColumnStats {
  std::vector<float> mean, std;
};

// The normalized input keys and, per key, which columns are continuous (statistics computed); the
// others (cos, sin, one-hot, flags) keep mean 0, std 1.
struct NormKey {
  const char* name;
  int columns;
  std::vector<int> continuous;
};
const std::vector<NormKey>& norm_keys();

class NormStats {
 public:
  std::map<std::string, ColumnStats> keys;  // every entry of norm_keys()
  ColumnStats trajectory;                   // 4 columns: x, y, cos, sin
  std::string source;                       // a data file, or "diffusion_planner"
  int64_t num_samples = 0;

  // Diffusion Planner's fixed constants (appendix A.2); ego_agent_past, which it lacks, gets
  // mean 0 and std 20 on positions and velocities (our choice).
  static NormStats diffusion_planner();
  // Mean 0, std 1 everywhere: batches carry raw values.
  static NormStats identity();

  static NormStats from_json(const json& j, const std::string& where);  // errors name `where`
  json to_json() const;
  static NormStats load(const std::string& path);
  void save(const std::string& path) const;  // atomic

  // (v - mean) / std over the last axis of `rows` rows of `key`; rows that were all zero stay zero.
  void normalize(const std::string& key, float* data, size_t rows) const;
  // Every key of norm_keys() in place, plus the (x, y) of neighbor_agents_future by the trajectory
  // rule (headings kept; unobserved rows stay zero). ego_agent_future is left raw.
  void normalize(SceneSample& s) const;
  // n poses (x, y, heading) -> n x (x, y, cos, sin) normalized, and back (heading = atan2(sin, cos)).
  void normalize_trajectory(const float* xyh, size_t n, float* out) const;
  void denormalize_trajectory(const float* in, size_t n, float* xyh) const;

 private:
  static NormStats from_json_checked(const json& j, const std::string& where);
};

// Statistics of the continuous columns over every sample of the files (padding rows ignored);
// trajectory x mean and std over all ego_agent_future points. Parallel over chunks, summed in chunk
// order: the result does not depend on the thread count.
NormStats compute_stats(const std::vector<std::string>& files, int64_t max_samples = 0);

}  // namespace tddm::data
