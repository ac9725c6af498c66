// SceneBatch: key access and assembly of samples into a normalized batch.
#include "data/batch.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "data/augment.h"
#include "util/error.h"

namespace tddm::data {

std::vector<float>* SceneBatch::key(const std::string& name) {
  return const_cast<std::vector<float>*>(static_cast<const SceneBatch*>(this)->key(name));
}

const std::vector<float>* SceneBatch::key(const std::string& name) const {
  const SceneKey* k = find_scene_key(name);
  return k ? &(this->*(k->batch)) : nullptr;
}

SceneBatch empty_batch(int size) {
  SceneBatch b;
  b.size = size;
  for (const SceneKey& k : scene_keys()) b.key(k.name)->assign(size_t(size) * elements(k), 0.0f);
  b.ego_future_traj.assign(size_t(size) * kFuture * 4, 0.0f);
  b.scenario_id.resize(size_t(size));
  b.scenario_type.resize(size_t(size));
  b.frame_index.resize(size_t(size));
  b.index.resize(size_t(size));
  b.augmented.resize(size_t(size));
  return b;
}

void put_sample(SceneBatch& b, int slot, SceneSample& s, const NormStats& stats, int64_t index, bool augmented,
                const InputRules& rules) {
  TDDM_CHECK(slot >= 0 && slot < b.size, "put_sample: slot ", slot, " outside a batch of ", b.size);
  hide_slow_ego_state(s, rules.ego_state_min_speed);
  const RoutePose pose = rules.ego_route_pose ? route_pose(s) : RoutePose{};
  // Raw future first: the metrics want metres, the target wants TDDM's normalization of the same poses.
  std::memcpy(&b.ego_agent_future[size_t(slot) * kFuture * 3], s.ego_agent_future.data(), sizeof(float) * kFuture * 3);
  stats.normalize_trajectory(s.ego_agent_future.data(), kFuture, &b.ego_future_traj[size_t(slot) * kFuture * 4]);
  stats.normalize(s);
  for (const SceneKey& k : scene_keys()) {
    if (std::string(k.name) == "ego_agent_future") continue;
    const size_t n = elements(k);
    float* dst = b.key(k.name)->data() + size_t(slot) * n;
    if (k.is_bool) {
      const uint8_t* src = s.bools(k.name)->data();
      for (size_t i = 0; i < n; ++i) dst[i] = float(src[i]);
    } else {
      std::memcpy(dst, s.floats(k.name)->data(), sizeof(float) * n);
    }
  }
  if (rules.ego_route_pose) {  // normalized space: one metre per unit (data::InputRules)
    float* e = &b.ego_current_state[size_t(slot) * 10];
    e[1] = float(std::clamp(pose.offset, -kRoutePoseMaxOffset, kRoutePoseMaxOffset));
    e[2] = float(std::cos(pose.heading)), e[3] = float(std::sin(pose.heading));
  }
  b.scenario_id[slot] = std::move(s.scenario_id);
  b.scenario_type[slot] = std::move(s.scenario_type);
  b.frame_index[slot] = s.frame_index;
  b.index[slot] = index;
  b.augmented[slot] = augmented ? 1 : 0;
}

}  // namespace tddm::data
