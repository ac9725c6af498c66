# The benchmark drivers behind `tddm bench`: each measures and returns its figures as rows; the CLI
# only parses options and prints. Figures are printed, never asserted (tests check what they count).
add_library(tddm_bench STATIC
  timing.cpp
  reference.cpp
  ops.cpp
  peak.cpp
  model.cpp
  plan.cpp
  planners.cpp
  data.cpp
  comm.cpp
)
target_link_libraries(tddm_bench PUBLIC tddm_train tddm_infer tddm_sim tddm_data tddm_autograd tddm_dist tddm_util)
