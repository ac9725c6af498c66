# tddm sweep: grids of training configs x seeds, trained, simulated and ledgered (sweep.h).
add_library(tddm_sweep STATIC
  cells.cpp
  run.cpp
  report.cpp
)
target_link_libraries(tddm_sweep PUBLIC tddm_train tddm_infer tddm_sim tddm_data tddm_util)
