add_library(tddm_data STATIC
  geometry.cpp
  render.cpp
  scenario.cpp
  h5_table.cpp
  scenario_write.cpp
  scenario_read.cpp
  snapshot.cpp
  grid_scenario.cpp
  scene.cpp
  features.cpp
  scene_dataset.cpp
  scene_dataset_write.cpp
  scenes_from_scenarios.cpp
  chunk_pipeline.cpp
  stats.cpp
  augment.cpp
  batch.cpp
  loader.cpp
  anchors.cpp
)
# k-means (anchors.cpp) runs its distance matmul on the engine: a private edge, so sim and world,
# which link data, do not get the engine.
target_link_libraries(tddm_data PUBLIC tddm_util PRIVATE tddm_autograd)
