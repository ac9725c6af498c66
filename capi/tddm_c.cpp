// The C interface of include/tddm/tddm.h over the engine: each entry point catches every exception
// and turns it into a status and the thread's last error message.
#include "tddm/tddm.h"

#include <memory>
#include <new>
#include <string>
#include <vector>

#include "data/scene.h"
#include "data/scene_dataset.h"
#include "infer/planner.h"
#include "util/error.h"
#include "util/threads.h"

struct tddm_scene {
  tddm::data::SceneSample sample = tddm::data::SceneSample::zeros();
};
struct tddm_scenes {
  std::unique_ptr<tddm::data::SceneDataset> dataset;
};
struct tddm_planner {
  std::unique_ptr<tddm::infer::TddmPlanner> planner;
};

namespace {

thread_local std::string last_error;

// Runs f, mapping what it throws to a status and a message.
template <class F>
tddm_status guarded(F&& f) {
  try {
    f();
    last_error.clear();
    return TDDM_OK;
  } catch (const tddm::Error& e) {
    last_error = e.what();
    return TDDM_ERROR;
  } catch (const std::bad_alloc&) {
    last_error = "out of memory";
    return TDDM_INTERNAL_ERROR;
  } catch (const std::exception& e) {
    last_error = e.what();
    return TDDM_INTERNAL_ERROR;
  }
}

tddm_status null_argument(const char* fn, const char* what) {
  last_error = tddm::cat(fn, ": ", what, " is NULL");
  return TDDM_INVALID_ARGUMENT;
}

}  // namespace

extern "C" {

int tddm_api_version(void) { return TDDM_API_VERSION; }
const char* tddm_last_error(void) { return last_error.c_str(); }

tddm_status tddm_set_threads(int threads) {
  return guarded([&] {
    TDDM_CHECK(threads >= 1, "tddm_set_threads: threads must be at least 1, got ", threads);
    tddm::set_num_threads(threads);
  });
}

tddm_status tddm_scene_create(tddm_scene** out) {
  if (!out) return null_argument("tddm_scene_create", "out");
  return guarded([&] { *out = new tddm_scene; });
}
void tddm_scene_destroy(tddm_scene* scene) { delete scene; }

size_t tddm_scene_key_elements(const char* key) {
  const tddm::data::SceneKey* k = key ? tddm::data::find_scene_key(key) : nullptr;
  return k ? tddm::data::elements(*k) : 0;
}

tddm_status tddm_scene_set(tddm_scene* scene, const char* key, const float* values, size_t count) {
  if (!scene) return null_argument("tddm_scene_set", "scene");
  if (!values) return null_argument("tddm_scene_set", "values");
  return guarded([&] {
    TDDM_CHECK(key != nullptr, "scene: key is NULL");
    scene->sample.set_values(key, values, count);
  });
}

tddm_status tddm_scene_get(const tddm_scene* scene, const char* key, float* values, size_t count) {
  if (!scene) return null_argument("tddm_scene_get", "scene");
  if (!values) return null_argument("tddm_scene_get", "values");
  return guarded([&] {
    TDDM_CHECK(key != nullptr, "scene: key is NULL");
    scene->sample.get_values(key, values, count);
  });
}

tddm_status tddm_scenes_open(const char* path, tddm_scenes** out) {
  if (!path) return null_argument("tddm_scenes_open", "path");
  if (!out) return null_argument("tddm_scenes_open", "out");
  return guarded([&] {
    auto s = std::make_unique<tddm_scenes>();
    s->dataset = std::make_unique<tddm::data::SceneDataset>(path);
    *out = s.release();
  });
}
void tddm_scenes_close(tddm_scenes* scenes) { delete scenes; }
int64_t tddm_scenes_count(const tddm_scenes* scenes) { return scenes ? scenes->dataset->size() : 0; }

tddm_status tddm_scenes_read(tddm_scenes* scenes, int64_t index, tddm_scene* into) {
  if (!scenes) return null_argument("tddm_scenes_read", "scenes");
  if (!into) return null_argument("tddm_scenes_read", "into");
  return guarded([&] {
    const auto& ds = *scenes->dataset;
    TDDM_CHECK(index >= 0 && index < ds.size(), ds.path(), ": sample ", index, " out of range [0, ", ds.size(), ")");
    into->sample = scenes->dataset->read(index);
  });
}

tddm_status tddm_planner_create(const char* model_dir, const char* const* overrides, size_t n_overrides, tddm_planner** out) {
  if (!model_dir) return null_argument("tddm_planner_create", "model_dir");
  if (!out) return null_argument("tddm_planner_create", "out");
  if (n_overrides > 0 && !overrides) return null_argument("tddm_planner_create", "overrides");
  return guarded([&] {
    std::vector<std::string> o;
    for (size_t i = 0; i < n_overrides; ++i) {
      TDDM_CHECK(overrides[i] != nullptr, "tddm_planner_create: override ", i, " is NULL");
      o.emplace_back(overrides[i]);
    }
    auto p = std::make_unique<tddm_planner>();
    p->planner = std::make_unique<tddm::infer::TddmPlanner>(model_dir, o);
    *out = p.release();
  });
}
void tddm_planner_destroy(tddm_planner* planner) { delete planner; }

tddm_status tddm_plan_scene(tddm_planner* planner, const tddm_scene* scene, tddm_plan* out) {
  if (!planner) return null_argument("tddm_plan_scene", "planner");
  if (!scene) return null_argument("tddm_plan_scene", "scene");
  if (!out) return null_argument("tddm_plan_scene", "out");
  return guarded([&] {
    const tddm::infer::PlanOutput p = planner->planner->plan_sample(scene->sample);
    TDDM_CHECK(p.plan.size() == TDDM_PLAN_POINTS, "tddm_plan_scene: the model plans ", p.plan.size(), " points, the C interface ",
               TDDM_PLAN_POINTS);
    for (int t = 0; t < TDDM_PLAN_POINTS; ++t) {
      out->poses[t][0] = p.plan[t].x, out->poses[t][1] = p.plan[t].y, out->poses[t][2] = p.plan[t].heading;
    }
    out->paths = int(p.kept_anchor.size());
    out->kept_anchor[0] = p.kept_anchor[0];
    out->kept_anchor[1] = p.kept_anchor.size() > 1 ? p.kept_anchor[1] : -1;
    out->kept_probability = p.proposal_probability.empty() ? 0.0 : p.proposal_probability[0];
  });
}

}  // extern "C"
