// The Python module tddm._tddm (pybind11): the planner, the scene and scenario readers, the feature
// builder and the closed-loop simulator, numpy in and numpy out. python/tddm/__init__.py is the
// public face; errors raise tddm.Error with the CLI's one-line messages.
#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <atomic>
#include <cstring>

#include "data/features.h"
#include "data/scenario_io.h"
#include "data/scene.h"
#include "data/scene_dataset.h"
#include "infer/hybrid.h"
#include "infer/planner.h"
#include "sim/evaluate.h"
#include "sim/registry.h"
#include "util/error.h"
#include "util/threads.h"

namespace py = pybind11;
using namespace tddm;

namespace {

using FloatArray = py::array_t<float, py::array::c_style | py::array::forcecast>;

py::array_t<float> to_numpy(const std::vector<float>& v, const std::vector<int>& shape) {
  std::vector<py::ssize_t> dims(shape.begin(), shape.end());
  py::array_t<float> a(dims);
  std::memcpy(a.mutable_data(), v.data(), sizeof(float) * v.size());
  return a;
}

// A sample as {key: array at the key's shape} plus its labels.
py::dict scene_to_dict(const data::SceneSample& s) {
  py::dict d;
  for (const data::SceneKey& k : data::scene_keys()) {
    if (k.is_bool) {
      const auto& src = s.*k.sample_bools;
      std::vector<float> v(src.begin(), src.end());
      d[k.name] = to_numpy(v, k.shape);
    } else {
      d[k.name] = to_numpy(s.*k.sample_floats, k.shape);
    }
  }
  d["scenario_id"] = s.scenario_id, d["scenario_type"] = s.scenario_type, d["frame_index"] = s.frame_index;
  return d;
}

// One sample from a dict of arrays (the keys' shapes, or a leading batch axis with `row`); absent keys
// stay zero, unknown keys are errors.
data::SceneSample scene_from_dict(const py::dict& d, py::ssize_t row = -1) {
  data::SceneSample s = data::SceneSample::zeros();
  for (const auto& [key_obj, value] : d) {
    const std::string key = py::str(key_obj);
    if (key == "scenario_id" || key == "scenario_type" || key == "frame_index") continue;
    const data::SceneKey* k = data::find_scene_key(key);
    TDDM_CHECK(k != nullptr, "scene: unknown key '", key, "' (docs/scene-tensors.md)");
    const FloatArray a = py::cast<FloatArray>(value);
    const size_t n = data::elements(*k);
    const float* src = a.data();
    if (row >= 0) {
      TDDM_CHECK(a.ndim() >= 1 && a.shape(0) > row && size_t(a.size()) == size_t(a.shape(0)) * n, "scene: key '", key,
                 "' is not a batch of ", n, "-value samples with row ", row);
      src += size_t(row) * n;
    } else {
      TDDM_CHECK(size_t(a.size()) == n, "scene: key '", key, "' has ", a.size(), " values, ", n, " expected",
                 size_t(a.size()) > n && size_t(a.size()) % n == 0 ? " (a batch of samples: Planner.plan_batch)" : "");
    }
    s.set_values(key, src, n);
  }
  return s;
}

py::array_t<double> poses_array(const std::vector<data::Pose>& poses) {
  py::array_t<double> a({py::ssize_t(poses.size()), py::ssize_t(3)});
  auto m = a.mutable_unchecked<2>();
  for (size_t t = 0; t < poses.size(); ++t) m(t, 0) = poses[t].x, m(t, 1) = poses[t].y, m(t, 2) = poses[t].heading;
  return a;
}

py::dict plan_to_dict(const infer::TddmPlanner& planner, const infer::PlanOutput& p) {
  py::dict d;
  d["poses"] = poses_array(p.plan);
  py::array_t<double> xycs({py::ssize_t(p.plan.size()), py::ssize_t(4)});
  auto m = xycs.mutable_unchecked<2>();
  for (size_t t = 0; t < p.plan.size(); ++t)
    m(t, 0) = p.plan[t].x, m(t, 1) = p.plan[t].y, m(t, 2) = std::cos(p.plan[t].heading), m(t, 3) = std::sin(p.plan[t].heading);
  d["trajectory"] = xycs;
  d["kept_anchor"] = p.kept_anchor;
  d["probability"] = p.proposal_probability.empty() ? 0.0 : p.proposal_probability[0];
  const int paths = p.trace.paths;
  d["scores"] = to_numpy(p.first_scores, {paths, int(p.first_scores.size()) / paths});
  d["normalized"] = to_numpy(p.trace.final_traj, {int(p.trace.final_traj.size() / 4), 4});
  (void)planner;
  return d;
}

// A Python callable as the simulator's planner: it gets the scene dict and the ego's state, returns
// 80 ego-frame poses [80, 3] (x, y, heading at t = 0.1 ... 8.0 s).
// The callable is held as a handle (no reference counting off the GIL); simulate() keeps it alive.
class CallablePlanner : public sim::Planner {
 public:
  explicit CallablePlanner(py::handle f) : f_(f) {}
  std::string name() const override { return "python"; }
  sim::Trajectory plan(const data::WorldSnapshot& snap) override {
    const data::SceneSample scene = data::build_scene(snap);
    const data::EgoState& e = snap.ego();
    py::gil_scoped_acquire gil;
    py::dict ego;
    ego["x"] = e.x, ego["y"] = e.y, ego["heading"] = e.heading, ego["vx"] = e.vx, ego["vy"] = e.vy;
    ego["ax"] = e.ax, ego["ay"] = e.ay, ego["steering"] = e.steering, ego["yaw_rate"] = e.yaw_rate;
    const py::array_t<double, py::array::c_style | py::array::forcecast> out = f_(scene_to_dict(scene), ego);
    // (out and the dicts are released here, with the GIL held)
    TDDM_CHECK(out.ndim() == 2 && out.shape(1) == 3 && out.shape(0) >= 1, "python planner: returned an array of shape [",
               out.ndim() > 0 ? out.shape(0) : 0, ", ...]; [80, 3] ego-frame poses (x, y, heading) expected");
    std::vector<data::Pose> poses;
    auto r = out.unchecked<2>();
    for (py::ssize_t t = 0; t < out.shape(0); ++t) {
      TDDM_CHECK(std::isfinite(r(t, 0)) && std::isfinite(r(t, 1)) && std::isfinite(r(t, 2)), "python planner: pose ", t, " is not finite");
      poses.push_back({r(t, 0), r(t, 1), r(t, 2)});
    }
    return infer::world_trajectory(poses, e.pose());
  }

 private:
  py::handle f_;
};

// Registers a callable under a fresh name for one simulate() call; afterwards the name's factory is a
// stub, so nothing of Python is left in the registry.
struct CallableRegistration {
  std::string name;
  CallableRegistration(const std::string& n, py::handle f) : name(n) {
    sim::register_planner(name, [f](const sim::PlannerArgs&) -> std::unique_ptr<sim::Planner> { return std::make_unique<CallablePlanner>(f); });
  }
  ~CallableRegistration() {
    sim::register_planner(name, [n = name](const sim::PlannerArgs&) -> std::unique_ptr<sim::Planner> {
      fail("planner '", n, "' was a Python callable of a simulate() call that has ended");
    });
  }
};

py::dict simulate(py::object planner, const std::string& scenarios, const std::string& mode, int jobs, const std::string& model,
                  const std::vector<std::string>& overrides, size_t limit) {
  static std::atomic<int> calls{0};
  std::string name;
  std::unique_ptr<CallableRegistration> registration;
  if (py::isinstance<py::str>(planner)) {
    name = py::cast<std::string>(planner);
  } else {
    TDDM_CHECK(PyCallable_Check(planner.ptr()), "simulate: planner must be a registered name or a callable");
    name = cat("python-", calls++);
    registration = std::make_unique<CallableRegistration>(name, planner);
  }
  const sim::SimMode sim_mode = sim::parse_sim_mode(mode);
  const sim::PlannerArgs args{model, overrides};
  sim::make_planner(name, args);  // an unknown name or bad override fails here, before any thread starts
  data::ScenarioFile file(scenarios);
  std::vector<size_t> indices;
  for (size_t i = 0; i < file.size() && (limit == 0 || i < limit); ++i) indices.push_back(i);
  sim::EvaluationOptions options;
  options.sim.mode = sim_mode;
  options.jobs = jobs > 0 ? jobs : num_threads();
  options.progress = false;
  std::vector<sim::ScenarioResult> results;
  {
    py::gil_scoped_release release;
    results = sim::evaluate_planner(file, indices, name, args, options);
  }
  const nlohmann::json j = sim::summary_to_json(sim::summarize(results), name, sim_mode, {{"scenario_file", scenarios}});
  return py::module_::import("json").attr("loads")(j.dump());
}

}  // namespace

PYBIND11_MODULE(_tddm, m) {
  m.doc() = "tddm's engine: the TDDM planner, scene and scenario files, the feature builder and the simulator";
  static py::exception<Error> error(m, "Error", PyExc_RuntimeError);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const Error& e) {
      py::set_error(error, e.what());
    }
  });
  m.def("set_threads", [](int n) {
    TDDM_CHECK(n >= 1, "threads must be at least 1, got ", n);
    set_num_threads(n);
  });
  m.def("num_threads", [] { return num_threads(); });
  m.def("scene_keys", [] {
    std::vector<std::pair<std::string, std::vector<int>>> keys;
    for (const auto& k : data::scene_keys()) keys.push_back({k.name, k.shape});
    return keys;
  });

  py::class_<infer::TddmPlanner>(m, "Planner")
      .def(py::init<const std::string&, const std::vector<std::string>&>(), py::arg("model_dir"), py::arg("overrides"))
      .def("plan", [](infer::TddmPlanner& p, const py::dict& scene) {
        const data::SceneSample s = scene_from_dict(scene);
        infer::PlanOutput out;
        {
          py::gil_scoped_release release;
          out = p.plan_sample(s);
        }
        return plan_to_dict(p, out);
      })
      .def("plan_row", [](infer::TddmPlanner& p, const py::dict& batch, py::ssize_t row) {
        const data::SceneSample s = scene_from_dict(batch, row);
        infer::PlanOutput out;
        {
          py::gil_scoped_release release;
          out = p.plan_sample(s);
        }
        return plan_to_dict(p, out);
      })
      .def_property_readonly("config", [](const infer::TddmPlanner& p) { return p.folder().config.dump(); })
      .def_property_readonly("anchors", [](const infer::TddmPlanner& p) { return p.folder().model_config.decoder.anchors; });

  py::class_<data::SceneDataset>(m, "SceneFile")
      .def(py::init<const std::string&>(), py::arg("path"))
      .def("__len__", [](const data::SceneDataset& d) { return d.size(); })
      .def("read", [](data::SceneDataset& d, int64_t i) {
        TDDM_CHECK(i >= 0 && i < d.size(), d.path(), ": sample ", i, " out of range [0, ", d.size(), ")");
        return scene_to_dict(d.read(i));
      })
      .def_property_readonly("path", &data::SceneDataset::path);

  py::class_<data::ScenarioFile>(m, "ScenarioFile")
      .def(py::init<const std::string&>(), py::arg("path"))
      .def("__len__", &data::ScenarioFile::size)
      .def_property_readonly("ids", &data::ScenarioFile::ids)
      .def_property_readonly("types", &data::ScenarioFile::types)
      .def("num_frames", &data::ScenarioFile::num_frames)
      .def("index_of", &data::ScenarioFile::index_of)
      .def("build_scene", [](const data::ScenarioFile& f, size_t index, int64_t frame) {
        TDDM_CHECK(index < f.size(), f.path(), ": scenario ", index, " out of range [0, ", f.size(), ")");
        TDDM_CHECK(frame >= 0 && frame < f.num_frames(index), f.path(), ": scenario ", f.ids()[index], " has ", f.num_frames(index),
                   " frames, not ", frame);
        return scene_to_dict(data::scene_from_log(f.read(index), frame));
      });

  m.def("simulate", &simulate, py::arg("planner"), py::arg("scenarios"), py::arg("mode") = "nr", py::arg("jobs") = 1,
        py::arg("model") = "", py::arg("overrides") = std::vector<std::string>{}, py::arg("limit") = 0);
  infer::register_tddm_planner();
  infer::register_hybrid_planner();
}
