# The single command-line program. Each area adds its cmd_*.cpp here and its library below.
add_executable(tddm
  main.cpp
  cmd_bench.cpp
  cmd_data.cpp
  cmd_model.cpp
  cmd_anchors.cpp
  cmd_train.cpp
  cmd_export.cpp
  cmd_infer.cpp
  cmd_sim.cpp
  cmd_metrics.cpp
  cmd_sweep.cpp
  cmd_world.cpp
)
target_link_libraries(tddm PRIVATE tddm_bench tddm_sweep tddm_infer tddm_train tddm_world tddm_sim tddm_nn tddm_autograd tddm_data tddm_dist tddm_util CLI11::CLI11)
set_target_properties(tddm PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
install(TARGETS tddm RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
