#include "infer/plan_trace.h"

#include "data/batch.h"
#include "util/files.h"
#include "util/h5.h"

namespace tddm::infer {

void write_plan_trace(const TddmPlanner& planner, const data::SceneSample& raw, const PlanOutput& p, const std::string& path) {
  data::SceneBatch b = data::empty_batch(1);
  data::SceneSample s = raw;
  data::put_sample(b, 0, s, planner.folder().stats, 0, false, planner.input_rules());
  const auto& cfg = planner.folder().model_config;
  AtomicPath out(path);
  {
    h5::File f = h5::File::create(out.temp());
    const h5::Location root = f.root();
    h5::Group scene = h5::Group::create(root, "scene");
    // The model's inputs, [1, per-sample shape] each, as the schema declares them.
    for (const char* key : {"neighbor_agents_past", "static_objects", "lanes", "lanes_speed_limit", "lanes_has_speed_limit",
                            "route_lanes", "ego_current_state"}) {
      const data::SceneKey& k = *data::find_scene_key(key);
      h5::Dims dims = {1};
      dims.insert(dims.end(), k.shape.begin(), k.shape.end());
      h5::write(scene.loc(), key, *b.key(key), dims);
    }
    const hsize_t M = hsize_t(cfg.decoder.anchors), T = hsize_t(cfg.future);
    h5::write(root, "anchors", planner.folder().anchors.normalized(planner.folder().stats), {M, T, 4});
    std::vector<float> noise;
    for (int path = 0; path < p.trace.paths; ++path)
      noise.insert(noise.end(), planner.noise_view().eps[path].begin(), planner.noise_view().eps[path].end());
    h5::write(root, "noise", noise, {hsize_t(p.trace.paths), M, T, 4});
    std::vector<int64_t> kept(p.kept_anchor.begin(), p.kept_anchor.end());
    h5::write(root, "kept_anchor", kept, {hsize_t(kept.size())});
    h5::write(root, "final", p.trace.final_traj, {T, 4});
    h5::set_attr(root, "sampler", planner.folder().sampler.to_json().dump());
    h5::set_attr(root, "calls", int64_t(p.trace.calls.size()));
    h5::Group calls = h5::Group::create(root, "calls");
    for (size_t i = 0; i < p.trace.calls.size(); ++i) {
      const auto& c = p.trace.calls[i];
      h5::Group g = h5::Group::create(calls.loc(), std::to_string(i));
      const hsize_t rows = hsize_t(c.logits.size());
      h5::write(g.loc(), "x", c.x, {rows, T, 4});
      h5::write(g.loc(), "x0", c.x0, {rows, T, 4});
      h5::write(g.loc(), "logits", c.logits, {rows});
    }
  }
  out.commit();
}

}  // namespace tddm::infer
