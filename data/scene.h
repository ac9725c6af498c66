// Scene tensors of one sample (docs/scene-tensors.md): the model's inputs and the ground-truth future,
// in the ego's frame at its rear axle, raw units. Shapes are fixed; padding rows are all zero.
#pragma once
#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace tddm::data {

struct SceneSample;
struct SceneBatch;

// One key of the scene schema, and where it lives in a sample and in a batch: the one list of the
// names, shapes and members (data/scene.cpp), which every reader, writer and name lookup walks.
struct SceneKey {
  const char* name;
  std::vector<int> shape;  // per sample
  bool is_bool;            // stored as uint8
  std::vector<float> SceneSample::*sample_floats = nullptr;   // float keys
  std::vector<uint8_t> SceneSample::*sample_bools = nullptr;  // bool keys
  std::vector<float> SceneBatch::*batch = nullptr;            // every key, as float
};

// Values per sample of a key: the product of its shape.
inline size_t elements(const SceneKey& k) {
  size_t n = 1;
  for (int d : k.shape) n *= size_t(d);
  return n;
}

// Sizes of the scene tensors (docs/scene-tensors.md).
constexpr int kAgents = 32, kPast = 21, kAgentCols = 11;
constexpr int kFuture = 80;
constexpr int kStatic = 5, kStaticCols = 10;
constexpr int kLanes = 70, kLanePoints = 20, kLaneCols = 12;
constexpr int kRouteLanes = 25;
constexpr int kEgoCols = 10, kEgoPastCols = 7;

// Every key of docs/scene-tensors.md section 1, in file order.
const std::vector<SceneKey>& scene_keys();
// The key of that name, or nullptr.
const SceneKey* find_scene_key(const std::string& name);
// The schema as JSON text (format, schema_version, keys with name, shape, dtype): what `tddm schema`
// prints and data/scene_schema.json holds for the Python converters.
std::string scene_schema_json();

struct SceneSample {
  std::vector<float> ego_current_state;           // [10]
  std::vector<float> ego_agent_past;              // [21, 7]
  std::vector<float> ego_agent_future;            // [80, 3]
  std::vector<float> neighbor_agents_past;        // [32, 21, 11]
  std::vector<float> neighbor_agents_future;      // [32, 80, 3]
  std::vector<float> static_objects;              // [5, 10]
  std::vector<float> lanes;                       // [70, 20, 12]
  std::vector<float> lanes_speed_limit;           // [70, 1]
  std::vector<uint8_t> lanes_has_speed_limit;     // [70, 1]
  std::vector<float> route_lanes;                 // [25, 20, 12]
  std::vector<float> route_lanes_speed_limit;     // [25, 1]
  std::vector<uint8_t> route_lanes_has_speed_limit;  // [25, 1]

  std::string scenario_id;
  std::string scenario_type;
  int64_t frame_index = 0;

  // Allocates every key at its shape, all zero.
  static SceneSample zeros();
  // Pointer to a float key by name, or nullptr for bool keys / unknown names.
  std::vector<float>* floats(const std::string& key);
  const std::vector<float>* floats(const std::string& key) const;
  std::vector<uint8_t>* bools(const std::string& key);
  const std::vector<uint8_t>* bools(const std::string& key) const;

  // The tensor `key` from `count` floats in file order (a bool key stores value != 0). Throws, naming
  // the key, on an unknown key, a count other than the key's size or a value that is not finite.
  void set_values(const std::string& key, const float* values, size_t count);
  // The tensor `key` as `count` floats (bool keys as 0 / 1); the same checks but finiteness.
  void get_values(const std::string& key, float* values, size_t count) const;
};

}  // namespace tddm::data
