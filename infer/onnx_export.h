// `tddm export-onnx`: a model folder's two deployment graphs, traced from the engine's own forward
// (infer/onnx_graph.h), beside the safetensors (docs/deployment.md):
//   encoder.onnx   scene tensors [B, slots, ...] -> tokens [B, T, D], key_mask [B, T], route [B, D],
//                  cross_k_i, cross_v_i [B, T, D] (decoder block i's cross-attention keys and values)
//   denoiser.onnx  one decoder call: key_mask, route, cross_k_i, cross_v_i, x_t [B, M, 80, 4], t [B, M, G]
//                  -> x0 [B, M, 80, 4] (the data estimate, overlap points dropped), logits [B, M]
//   onnx.json      inputs and outputs, sampler settings, the noise schedule, normalized anchors and
//                  the trajectory normalization: what a host loop needs besides the two graphs.
// B and M are dynamic axes ("batch", "anchors"); everything else is fixed by the model config.
#pragma once
#include <string>

#include "infer/model_folder.h"
#include "infer/onnx_proto.h"

namespace tddm::infer {

struct OnnxGraphs {
  onnx::ModelDef encoder, denoiser;
  json meta;
};

// What the graphs and onnx.json are made from: a model folder's parts, or (benchmarks) a model with
// random weights and anchors.
struct OnnxSource {
  nn::TddmModel& model;
  json model_json;                   // the model config as config.json holds it
  SamplerOptions sampler;
  std::vector<float> anchors;        // [M, 80, 4] normalized
  data::ColumnStats trajectory;      // the trajectory normalization (x, y, cos, sin)
  std::string source;                // where it came from (metadata)
};
OnnxSource onnx_source(const ModelFolder& folder);

// Traces both graphs.
OnnxGraphs trace_onnx_graphs(const OnnxSource& src);

// Writes encoder.onnx, denoiser.onnx and onnx.json into dir, each to a temporary name first.
void write_onnx_graphs(const OnnxGraphs& g, const std::string& dir);

// Writes encoder.onnx, denoiser.onnx and onnx.json into out_dir (default: the model folder), each to a
// temporary name first. Returns the three paths' folder.
std::string export_onnx(const std::string& model_dir, const std::string& out_dir = "");

}  // namespace tddm::infer
