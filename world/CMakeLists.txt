# The synthetic driving world: road networks, traffic, the expert driver and the 14 scenario types.
add_library(tddm_world STATIC
  curves.cpp
  layout.cpp
  map_builder.cpp
  junction_builder.cpp
  conflicts.cpp
  lane_path.cpp
  signals.cpp
  actors.cpp
  traffic.cpp
  driving.cpp
  lane_change.cpp
  pedestrians.cpp
  expert.cpp
  expert_tactics.cpp
  maker.cpp
  maker_people.cpp
  layouts.cpp
  tags.cpp
  road_helpers.cpp
  templates_common.cpp
  templates_junction.cpp
  templates_road.cpp
  templates_follow.cpp
  generate.cpp
  split.cpp
)
target_link_libraries(tddm_world PUBLIC tddm_sim tddm_data tddm_util)
