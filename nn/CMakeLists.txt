add_library(tddm_nn STATIC
  registry.cpp
  layers.cpp
  config.cpp
  encoder.cpp
  encoder_dense.cpp
  decoder.cpp
  model.cpp
  safetensors.cpp
  scene_buffers.cpp
  sampler_options.cpp
)
target_link_libraries(tddm_nn PUBLIC tddm_autograd tddm_util)
