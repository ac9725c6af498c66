#include "data/scene.h"

#include <algorithm>
#include <cmath>

#include <nlohmann/json.hpp>

#include "data/loader.h"
#include "data/scene_dataset.h"
#include "util/error.h"

namespace tddm::data {

const std::vector<SceneKey>& scene_keys() {
  using S = SceneSample;
  using B = SceneBatch;
  static const std::vector<SceneKey> keys = {
      {"ego_current_state", {kEgoCols}, false, &S::ego_current_state, nullptr, &B::ego_current_state},
      {"ego_agent_past", {kPast, kEgoPastCols}, false, &S::ego_agent_past, nullptr, &B::ego_agent_past},
      {"ego_agent_future", {kFuture, 3}, false, &S::ego_agent_future, nullptr, &B::ego_agent_future},
      {"neighbor_agents_past", {kAgents, kPast, kAgentCols}, false, &S::neighbor_agents_past, nullptr, &B::neighbor_agents_past},
      {"neighbor_agents_future", {kAgents, kFuture, 3}, false, &S::neighbor_agents_future, nullptr, &B::neighbor_agents_future},
      {"static_objects", {kStatic, kStaticCols}, false, &S::static_objects, nullptr, &B::static_objects},
      {"lanes", {kLanes, kLanePoints, kLaneCols}, false, &S::lanes, nullptr, &B::lanes},
      {"lanes_speed_limit", {kLanes, 1}, false, &S::lanes_speed_limit, nullptr, &B::lanes_speed_limit},
      {"lanes_has_speed_limit", {kLanes, 1}, true, nullptr, &S::lanes_has_speed_limit, &B::lanes_has_speed_limit},
      {"route_lanes", {kRouteLanes, kLanePoints, kLaneCols}, false, &S::route_lanes, nullptr, &B::route_lanes},
      {"route_lanes_speed_limit", {kRouteLanes, 1}, false, &S::route_lanes_speed_limit, nullptr, &B::route_lanes_speed_limit},
      {"route_lanes_has_speed_limit", {kRouteLanes, 1}, true, nullptr, &S::route_lanes_has_speed_limit,
       &B::route_lanes_has_speed_limit},
  };
  return keys;
}

const SceneKey* find_scene_key(const std::string& name) {
  for (const SceneKey& k : scene_keys())
    if (name == k.name) return &k;
  return nullptr;
}

std::string scene_schema_json() {
  using nlohmann::json;
  json keys = json::array();
  for (const SceneKey& k : scene_keys()) keys.push_back({{"name", k.name}, {"shape", k.shape}, {"dtype", k.is_bool ? "uint8" : "float32"}});
  const json j = {{"format", "tddm.scene_schema"}, {"schema_version", kSceneSchemaVersion}, {"keys", keys}};
  return j.dump(2) + "\n";
}

SceneSample SceneSample::zeros() {
  SceneSample s;
  for (const SceneKey& k : scene_keys()) {
    if (k.is_bool) s.bools(k.name)->assign(elements(k), 0);
    else s.floats(k.name)->assign(elements(k), 0.0f);
  }
  return s;
}

std::vector<float>* SceneSample::floats(const std::string& key) {
  return const_cast<std::vector<float>*>(static_cast<const SceneSample*>(this)->floats(key));
}

const std::vector<float>* SceneSample::floats(const std::string& key) const {
  const SceneKey* k = find_scene_key(key);
  return k && k->sample_floats ? &(this->*(k->sample_floats)) : nullptr;
}

std::vector<uint8_t>* SceneSample::bools(const std::string& key) {
  return const_cast<std::vector<uint8_t>*>(static_cast<const SceneSample*>(this)->bools(key));
}

const std::vector<uint8_t>* SceneSample::bools(const std::string& key) const {
  const SceneKey* k = find_scene_key(key);
  return k && k->sample_bools ? &(this->*(k->sample_bools)) : nullptr;
}

namespace {
const SceneKey& checked_key(const std::string& key, size_t count) {
  const SceneKey* k = find_scene_key(key);
  TDDM_CHECK(k != nullptr, "scene: unknown key '", key, "' (docs/scene-tensors.md)");
  TDDM_CHECK(count == elements(*k), "scene: key '", key, "' has ", elements(*k), " values, got ", count);
  return *k;
}
}  // namespace

void SceneSample::set_values(const std::string& key, const float* values, size_t count) {
  const SceneKey& k = checked_key(key, count);
  for (size_t i = 0; i < count; ++i) TDDM_CHECK(std::isfinite(values[i]), "scene: key '", key, "' value ", i, " is not finite");
  if (k.is_bool) {
    std::vector<uint8_t>& dst = this->*k.sample_bools;
    dst.resize(count);
    for (size_t i = 0; i < count; ++i) dst[i] = values[i] != 0.0f ? 1 : 0;
  } else {
    (this->*k.sample_floats).assign(values, values + count);
  }
}

void SceneSample::get_values(const std::string& key, float* values, size_t count) const {
  const SceneKey& k = checked_key(key, count);
  if (k.is_bool) {
    const std::vector<uint8_t>& src = this->*k.sample_bools;
    TDDM_CHECK(src.size() == count, "scene: key '", key, "' is not allocated");
    for (size_t i = 0; i < count; ++i) values[i] = float(src[i]);
  } else {
    const std::vector<float>& src = this->*k.sample_floats;
    TDDM_CHECK(src.size() == count, "scene: key '", key, "' is not allocated");
    std::copy(src.begin(), src.end(), values);
  }
}

}  // namespace tddm::data
