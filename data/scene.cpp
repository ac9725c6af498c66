#include "data/scene.h"

namespace tddm::data {

const std::vector<SceneKey>& scene_keys() {
  static const std::vector<SceneKey> keys = {
      {"ego_current_state", {kEgoCols}, false},
      {"ego_agent_past", {kPast, kEgoPastCols}, false},
      {"ego_agent_future", {kFuture, 3}, false},
      {"neighbor_agents_past", {kAgents, kPast, kAgentCols}, false},
      {"neighbor_agents_future", {kAgents, kFuture, 3}, false},
      {"static_objects", {kStatic, kStaticCols}, false},
      {"lanes", {kLanes, kLanePoints, kLaneCols}, false},
      {"lanes_speed_limit", {kLanes, 1}, false},
      {"lanes_has_speed_limit", {kLanes, 1}, true},
      {"route_lanes", {kRouteLanes, kLanePoints, kLaneCols}, false},
      {"route_lanes_speed_limit", {kRouteLanes, 1}, false},
      {"route_lanes_has_speed_limit", {kRouteLanes, 1}, true},
  };
  return keys;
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
  if (key == "ego_current_state") return &ego_current_state;
  if (key == "ego_agent_past") return &ego_agent_past;
  if (key == "ego_agent_future") return &ego_agent_future;
  if (key == "neighbor_agents_past") return &neighbor_agents_past;
  if (key == "neighbor_agents_future") return &neighbor_agents_future;
  if (key == "static_objects") return &static_objects;
  if (key == "lanes") return &lanes;
  if (key == "lanes_speed_limit") return &lanes_speed_limit;
  if (key == "route_lanes") return &route_lanes;
  if (key == "route_lanes_speed_limit") return &route_lanes_speed_limit;
  return nullptr;
}

std::vector<uint8_t>* SceneSample::bools(const std::string& key) {
  return const_cast<std::vector<uint8_t>*>(static_cast<const SceneSample*>(this)->bools(key));
}

const std::vector<uint8_t>* SceneSample::bools(const std::string& key) const {
  if (key == "lanes_has_speed_limit") return &lanes_has_speed_limit;
  if (key == "route_lanes_has_speed_limit") return &route_lanes_has_speed_limit;
  return nullptr;
}

}  // namespace tddm::data
