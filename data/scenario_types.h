// nuPlan's 14 scenario types (docs/simulation.md), in the order used for tables.
#pragma once
#include <array>
#include <string>
#include <string_view>

namespace tddm::data {

inline constexpr std::array<std::string_view, 14> kScenarioTypes = {
    "starting_left_turn",
    "starting_right_turn",
    "starting_straight_traffic_light_intersection_traversal",
    "stopping_with_lead",
    "high_lateral_acceleration",
    "high_magnitude_speed",
    "low_magnitude_speed",
    "traversing_pickup_dropoff",
    "waiting_for_pedestrian_to_cross",
    "behind_long_vehicle",
    "stationary_in_traffic",
    "near_multiple_vehicles",
    "changing_lane",
    "following_lane_with_lead",
};

// Index of a type name in kScenarioTypes, or -1.
inline int scenario_type_index(std::string_view name) {
  for (size_t i = 0; i < kScenarioTypes.size(); ++i)
    if (kScenarioTypes[i] == name) return int(i);
  return -1;
}

}  // namespace tddm::data
