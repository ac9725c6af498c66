#include "infer/onnx_export.h"

#include <filesystem>
#include <fstream>
#include <memory>

#include "infer/onnx_graph.h"
#include "nn/diffusion.h"
#include "nn/scene_buffers.h"
#include "util/files.h"

namespace tddm::infer {

namespace fs = std::filesystem;

namespace {

// Parameter data pointer -> its safetensors name.
std::map<const float*, std::string> parameter_names(nn::TddmModel& model) {
  std::map<const float*, std::string> names;
  auto& store = model.params().store();
  for (int i = 0; i < store.count(); ++i) names[store.value(ag::Param{i}).data()] = store.entry(i).name;
  return names;
}

// One traced forward with its own tape (the traces of one graph must be alive together).
struct TracedRun {
  std::unique_ptr<ag::Tape<float>> tape = std::make_unique<ag::Tape<float>>();
  nn::SceneBuffers scene;                    // the encoder trace's inputs
  std::vector<std::vector<float>> buffers;   // the denoiser trace's inputs
  onnx::Trace trace;
};

void encoder_trace(const OnnxSource& f, int64_t batch, TracedRun& r) {
  r.scene = nn::random_scene(batch, 8, 2, 20, 7);
  ag::NoGradGuard<float> guard(*r.tape);
  nn::Context ctx{*r.tape, f.model.params()};
  const nn::SceneVars v = nn::scene_vars(*r.tape, r.scene.view());
  const nn::Encoded enc = f.model.encode_dense(ctx, v);
  // The cross-attention keys and values of every decoder block, as the engine caches them per
  // planning call (Decoder::precompute): the denoiser reads them instead of recomputing them.
  const nn::Decoder::Cache cache = f.model.precompute(ctx, enc);
  r.trace.tape = r.tape.get();
  r.trace.inputs = {{"neighbor_agents_past", v.neighbor_agents_past.id()}, {"static_objects", v.static_objects.id()},
                    {"lanes", v.lanes.id()},
                    {"lanes_speed_limit", v.lanes_speed_limit.id()},
                    {"lanes_has_speed_limit", v.lanes_has_speed_limit.id()},
                    {"route_lanes", v.route_lanes.id()}};
  if (f.model.config().encoder.ego_state_token) r.trace.inputs.push_back({"ego_current_state", v.ego_current_state.id()});
  r.trace.outputs = {{"tokens", enc.tokens.id()}, {"key_mask", enc.mask.id()}, {"route", enc.route.id()}};
  for (size_t i = 0; i < cache.kv.size(); ++i) {
    r.trace.outputs.push_back({cat("cross_k_", i), cache.kv[i].k.id()});
    r.trace.outputs.push_back({cat("cross_v_", i), cache.kv[i].v.id()});
  }
  r.trace.symbol_values = {batch};
}

void denoiser_trace(const OnnxSource& f, int64_t B, int64_t M, TracedRun& r) {
  const nn::ModelConfig& c = f.model.config();
  const int64_t T = c.scene_tokens(), D = c.hidden, G = c.decoder.groups, N = c.decoder.segments, L = c.segment_len();
  ag::Tape<float>& tape = *r.tape;
  ag::NoGradGuard<float> guard(tape);
  nn::Context ctx{tape, f.model.params()};
  auto input = [&](ag::Shape s, float v) {
    r.buffers.emplace_back(size_t(s.numel()), v);
    return tape.constant(ag::Tensor<float>(r.buffers.back().data(), s));
  };
  r.buffers.reserve(size_t(4 + 2 * c.decoder.depth));
  nn::Encoded enc;
  enc.mask = input(ag::Shape{B, T}, 1.0f);
  enc.key_mask = enc.mask.value();
  enc.route = input(ag::Shape{B, D}, 0.1f);
  nn::Decoder::Cache cache;
  for (int i = 0; i < c.decoder.depth; ++i) cache.kv.push_back({input(ag::Shape{B, T, D}, 0.1f), input(ag::Shape{B, T, D}, -0.1f)});
  enc.tokens = cache.kv[0].k;  // the decoder reads only the batch size from the tokens
  const nn::Var x_t = input(ag::Shape{B, M, c.future, 4}, 0.0f), t = input(ag::Shape{B, M, G}, 0.5f);
  const nn::DecoderOutput out = f.model.decode(ctx, enc, cache, x_t, ag::reshape(t, ag::Shape{B * M * G}));
  // The data estimate without each segment's overlap point, as the sampler reads it (infer/sampler.cpp).
  const nn::Var seg = ag::reshape(out.traj, ag::Shape{B, M, N, L + 1, 4});
  const nn::Var x0 = ag::reshape(ag::slice(seg, 3, 1, L), ag::Shape{B, M, N * L, 4});
  r.trace.tape = &tape;
  r.trace.inputs = {{"key_mask", enc.mask.id()}, {"route", enc.route.id()}};
  for (size_t i = 0; i < cache.kv.size(); ++i) {
    r.trace.inputs.push_back({cat("cross_k_", i), cache.kv[i].k.id()});
    r.trace.inputs.push_back({cat("cross_v_", i), cache.kv[i].v.id()});
  }
  r.trace.inputs.push_back({"x_t", x_t.id()});
  r.trace.inputs.push_back({"t", t.id()});
  r.trace.outputs = {{"x0", x0.id()}, {"logits", out.logits.id()}};
  r.trace.symbol_values = {B, M};
}

onnx::ModelDef model_def(onnx::GraphDef g, const OnnxSource& f, const std::string& doc) {
  onnx::ModelDef m;
  m.graph = std::move(g);
  m.producer_version = std::to_string(nn::kModelFolderVersion);
  m.doc = doc;
  m.metadata = {{"tddm.model", f.model_json.dump()}, {"tddm.source", f.source}};
  return m;
}

json value_infos(const std::vector<onnx::ValueInfo>& vs) {
  json out = json::array();
  for (const auto& v : vs) {
    json dims = json::array();
    for (const auto& d : v.dims) {
      if (std::holds_alternative<int64_t>(d)) dims.push_back(std::get<int64_t>(d));
      else dims.push_back(std::get<std::string>(d));
    }
    out.push_back({{"name", v.name}, {"shape", dims}, {"dtype", "float32"}});
  }
  return out;
}

void write_bytes_atomic(const std::string& path, const std::string& bytes) {
  AtomicPath out(path);
  {
    std::ofstream f(out.temp(), std::ios::binary);
    f.write(bytes.data(), std::streamsize(bytes.size()));
    TDDM_CHECK(f.good(), path, ": cannot write");
  }
  out.commit();
}

}  // namespace

OnnxSource onnx_source(const ModelFolder& folder) {
  return {*folder.model, folder.config.at("model"), folder.sampler, folder.anchors.normalized(folder.stats), folder.stats.trajectory,
          folder.dir};
}

OnnxGraphs trace_onnx_graphs(const OnnxSource& f) {
  const auto params = parameter_names(f.model);
  OnnxGraphs g;
  {
    TracedRun base, more;
    encoder_trace(f, 2, base);
    encoder_trace(f, 3, more);
    const std::vector<onnx::Symbol> symbols = {{"batch", "lanes", 0}};
    g.encoder = model_def(onnx::graph_from_traces("tddm_encoder", symbols, base.trace, {more.trace}, params), f,
                          "TDDM scene and route encoder: normalized scene tensors -> tokens, key mask, route");
  }
  {
    TracedRun base, more_batch, more_anchors;
    denoiser_trace(f, 2, 3, base);
    denoiser_trace(f, 3, 3, more_batch);
    denoiser_trace(f, 2, 5, more_anchors);
    const std::vector<onnx::Symbol> symbols = {{"batch", "x_t", 0}, {"anchors", "x_t", 1}};
    g.denoiser = model_def(onnx::graph_from_traces("tddm_denoiser", symbols, base.trace, {more_batch.trace, more_anchors.trace}, params), f,
                           "TDDM denoiser: one decoder call -> data estimate x0 and anchor logits");
  }
  const nn::ModelConfig& c = f.model.config();
  const nn::VpSchedule sched;
  g.meta = {{"format", "tddm.onnx"},
            {"format_version", 1},
            {"opset", g.encoder.opset},
            {"encoder", {{"file", "encoder.onnx"}, {"inputs", value_infos(g.encoder.graph.inputs)}, {"outputs", value_infos(g.encoder.graph.outputs)}}},
            {"denoiser", {{"file", "denoiser.onnx"}, {"inputs", value_infos(g.denoiser.graph.inputs)}, {"outputs", value_infos(g.denoiser.graph.outputs)}}},
            {"model", {{"groups", c.decoder.groups}, {"segments", c.decoder.segments}, {"anchors", c.decoder.anchors}, {"future", c.future},
                       {"ego_state_token", c.encoder.ego_state_token}}},
            {"sampler", f.sampler.to_json()},
            {"schedule", {{"kind", "vp_linear"}, {"beta_min", sched.beta_min}, {"beta_max", sched.beta_max}}},
            {"trajectory_normalization", {{"mean", f.trajectory.mean}, {"std", f.trajectory.std},
                                          {"rule", "normalized u -> metres v = u * std + mean per column (x, y, cos, sin); heading = atan2(sin, cos)"}}},
            {"anchors_normalized", f.anchors}};
  return g;
}

void write_onnx_graphs(const OnnxGraphs& g, const std::string& dir) {
  make_dirs(dir);
  write_bytes_atomic((fs::path(dir) / "encoder.onnx").string(), onnx::serialize(g.encoder));
  write_bytes_atomic((fs::path(dir) / "denoiser.onnx").string(), onnx::serialize(g.denoiser));
  write_text_atomic((fs::path(dir) / "onnx.json").string(), g.meta.dump(1) + "\n");
}

std::string export_onnx(const std::string& model_dir, const std::string& out_dir) {
  const ModelFolder folder = load_model_folder(model_dir);
  const std::string dir = out_dir.empty() ? model_dir : out_dir;
  write_onnx_graphs(trace_onnx_graphs(onnx_source(folder)), dir);
  return dir;
}

}  // namespace tddm::infer
