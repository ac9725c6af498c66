// The feature builder: one function from a world snapshot to the scene tensors of docs/scene-tensors.md.
// The dataset exporter (`tddm scenes`) feeds it snapshots taken from logs and the simulator feeds it
// its live state every step: the same code, so training and closed loop see identical inputs.
//
// Frame: the ego's rear axle now, x forward, y left. Agents are at their box centres.
// Selection (Diffusion Planner's rules; docs/scene-tensors.md):
// - neighbours: dynamic agents valid now, nearest first by distance from the ego's rear axle to the
//   box centre; at most max_ped_bike pedestrians + bicycles unless vehicles leave slots free; 32 slots.
//   Missing past frames take the nearest later observed state (forward padding).
// - static objects: the 5 nearest.
// - lanes (and lane connectors): those whose centreline comes within lane_radius of the ego; the 70
//   nearest by that distance (Choice: distance to the centreline's segments, which equals the minimum
//   point distance on densely sampled lanes and stays right on long two-point lanes); each of the
//   centreline and both boundaries resampled to 20 points evenly in arc length.
// - route lanes: the first 25 of the selected lanes (nearest first) whose roadblock is in the route.
#pragma once
#include <cstdint>
#include <vector>

#include "data/scenario.h"
#include "data/scene.h"
#include "data/snapshot.h"

namespace tddm::data {

struct FeatureOptions {
  double lane_radius = 100.0;  // m
  int max_ped_bike = 10;
};

// What went into the slots: the ids per row (-1 for empty slots). The future needs agent_ids.
struct SceneSelection {
  std::vector<int64_t> agent_ids;       // kAgents
  std::vector<int64_t> static_ids;      // kStatic
  std::vector<int64_t> lane_ids;        // kLanes
  std::vector<int64_t> route_lane_ids;  // kRouteLanes
};

// Builds every input key of the sample (ego_agent_future and neighbor_agents_future stay zero).
// ego_current_state = [0, 0, 1, 0, vx, vy, ax, ay, steering, yaw rate]: body-frame velocity and
// acceleration from the current ego state; yaw rate = wrapped heading change over the last two
// history frames / 0.1 s, clipped to +-0.95 rad/s; steering = atan(unclipped yaw rate * wheelbase / |vx|),
// clipped to +-2pi/3; both 0 when |vx| < 0.2 m/s. ego_agent_past holds the 21 history poses with
// their velocities rotated into the current frame, valid = 0 on frames padded by the snapshot.
SceneSample build_scene(const WorldSnapshot& snap, const FeatureOptions& opt = {}, SceneSelection* selection = nullptr);

// Fills ego_agent_future (rear axle) and neighbor_agents_future (box centres, the agents of
// selection.agent_ids in their slots) with (x, y, heading) at frames frame+1 ... frame+80 in the ego
// frame at `frame`. Unobserved agent frames and frames past the end of the log stay zero.
void fill_future_from_log(const Scenario& s, int64_t frame, const SceneSelection& selection, SceneSample& out);

// snapshot_from_log + build_scene + fill_future_from_log, with scenario_id, scenario_type and
// frame_index set: one training sample.
SceneSample scene_from_log(const Scenario& s, int64_t frame, const FeatureOptions& opt = {});

// Frames of a scenario that make complete samples (2 s of history, 8 s of future): 20, 20 + every, ...
// up to num_frames - 81.
std::vector<int64_t> sample_frames(const Scenario& s, int every = 1);

}  // namespace tddm::data
