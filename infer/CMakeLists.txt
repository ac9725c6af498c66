add_library(tddm_infer STATIC
  solver.cpp
  sampler.cpp
  model_folder.cpp
  planner.cpp
  hybrid.cpp
  open_loop.cpp
  open_loop_run.cpp
  plan_svg.cpp
  plan_trace.cpp
  probe.cpp
  onnx_proto.cpp
  onnx_graph.cpp
  onnx_ops.cpp
  onnx_export.cpp
)
target_link_libraries(tddm_infer PUBLIC tddm_nn tddm_sim tddm_data tddm_autograd tddm_util)
