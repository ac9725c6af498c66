"""tddm from Python: the TDDM planner, the scene and scenario files, the feature builder and the
closed-loop simulator with nuPlan's scoring rules, on the C++ engine (numpy in, numpy out).

    import tddm
    planner = tddm.Planner("models/tddm-world", threads=1, cfg_scale=1.25)
    scenes = tddm.open_scenes("cache/world/world-201-140/scenes.h5")
    result = planner.plan(scenes[3])            # result["poses"]: [80, 3] x, y, heading (ego frame, m)
    scenarios = tddm.open_scenarios("runs/baselines/splits/dev/scenarios.h5")
    scene = tddm.build_scene(scenarios, 0, 20)   # the feature builder at frame 20
    summary = tddm.simulate("idm", "runs/baselines/splits/dev/scenarios.h5")
    summary = tddm.simulate(my_planner, "...")   # my_planner(scene, ego) -> [80, 3] ego-frame poses

Errors raise tddm.Error with the CLI's one-line messages.
"""
from . import _tddm
from ._tddm import Error

__all__ = ["Error", "Planner", "open_scenes", "open_scenarios", "build_scene", "simulate", "scene_keys", "set_threads"]

scene_keys = _tddm.scene_keys
set_threads = _tddm.set_threads


def _overrides(kwargs):
    out = []
    for key, value in kwargs.items():
        if isinstance(value, bool):
            value = "true" if value else "false"
        out.append("inference.%s=%s" % (key, value))
    return out


class Planner:
    """A model folder's planner. Keyword arguments are sampler settings (nn/sampler_options.h:
    steps, cfg_scale, asymmetric_cfg, ...), as `inference.KEY=value` on the command line; threads
    sets the engine's threads for the process."""

    def __init__(self, model_dir, threads=None, **sampler):
        if threads is not None:
            _tddm.set_threads(int(threads))
        self._planner = _tddm.Planner(str(model_dir), _overrides(sampler))

    def plan(self, scene):
        """scene: {key: array} of one sample (the keys of tddm.scene_keys(); absent ones are zero).
        -> {"poses": [80, 3] x, y, heading; "trajectory": [80, 4] x, y, cos, sin (metres, ego frame);
        "kept_anchor", "probability", "scores": [paths, M] first-call logits, "normalized": the
        model-space plan}."""
        return self._planner.plan(dict(scene))

    def plan_batch(self, scenes):
        """scenes: {key: [B, ...]} -> a list of B results, each as plan() gives."""
        rows = {len(v) for k, v in scenes.items() if k not in ("scenario_id", "scenario_type", "frame_index")}
        if len(rows) != 1:
            raise Error("plan_batch: the keys have different batch sizes %s" % sorted(rows))
        return [self._planner.plan_row(dict(scenes), i) for i in range(rows.pop())]

    @property
    def anchors(self):
        return self._planner.anchors


class _Scenes:
    def __init__(self, path):
        self._file = _tddm.SceneFile(str(path))

    def __len__(self):
        return len(self._file)

    def __getitem__(self, i):
        if i < 0:
            i += len(self)
        return self._file.read(i)

    def __iter__(self):
        return (self[i] for i in range(len(self)))


def open_scenes(path):
    """A scene-tensor file (tddm generate / tddm scenes / the converters): len() and [i] -> scene dict."""
    return _Scenes(path)


def open_scenarios(path):
    """A scenario file: len(), .ids, .types, .num_frames(i), .index_of(id)."""
    return _tddm.ScenarioFile(str(path))


def build_scene(scenarios, scenario, frame):
    """The feature builder: the scene tensors of a scenario (index or id) at a frame, as a dict."""
    if isinstance(scenario, str):
        index = scenarios.index_of(scenario)
        if index < 0:
            raise Error("build_scene: no scenario '%s'" % scenario)
        scenario = index
    return scenarios.build_scene(int(scenario), int(frame))


def simulate(planner, scenarios, mode="nr", jobs=1, model=None, overrides=(), limit=0):
    """Closed-loop simulation and nuPlan's scores of a planner over a scenario file -> the summary
    (as `tddm simulate` writes summary.json). planner: a registered name ("idm", "pdm-closed",
    "constant-velocity", "tddm" with model=DIR, ...) or a callable f(scene, ego) -> [80, 3] ego-frame
    poses (x, y, heading at 0.1 ... 8.0 s), ego being the world-frame state {x, y, heading, vx, ...}."""
    return _tddm.simulate(planner, str(scenarios), mode, int(jobs), "" if model is None else str(model), list(overrides),
                          int(limit))
