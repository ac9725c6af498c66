add_library(tddm_train STATIC
  config.cpp
  objective.cpp
  optimizer.cpp
  checkpoint.cpp
  step.cpp
  validate.cpp
  trainer.cpp
  plot.cpp
  export.cpp
  init.cpp
  prepare.cpp
  stages.cpp
)
target_link_libraries(tddm_train PUBLIC tddm_nn tddm_data tddm_autograd tddm_util tddm_dist PRIVATE tddm_world)
