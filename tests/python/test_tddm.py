"""The Python module (issue 18): the planner equals `tddm plan` bit for bit, overrides and threads
behave as on the command line, a Python-callable constant-velocity planner scores exactly what
`--planner constant-velocity` does, the feature builder gives the scene file's tensors, and bad input
raises tddm.Error with the CLI's message."""
import json
import os
import subprocess
import tempfile

import h5py
import numpy as np
import pytest

import tddm

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
TDDM = os.environ.get("TDDM_BINARY", os.path.join(ROOT, "build", "tddm"))
MODEL = os.path.join(ROOT, "models", "tddm-world")


@pytest.fixture(scope="module")
def world():
    tmp = tempfile.mkdtemp(prefix="tddm_py_")
    out = os.path.join(tmp, "world")
    subprocess.run([TDDM, "generate", "--out", out, "--scenarios", "4", "--seed", "5", "--jobs", "1"], check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return {"dir": tmp, "scenes": os.path.join(out, "scenes.h5"), "scenarios": os.path.join(out, "scenarios.h5")}


def engine_plan(world, index, *overrides):
    trace = os.path.join(world["dir"], "trace.h5")
    subprocess.run([TDDM, "plan", "--model", MODEL, "--scenes", world["scenes"], "--index", str(index), "--trace", trace,
                    *overrides], check=True, stdout=subprocess.DEVNULL)
    with h5py.File(trace, "r") as f:
        return f["final"][()], list(f["kept_anchor"][()])


def test_plan_equals_tddm_plan_bit_for_bit(world):
    planner = tddm.Planner(MODEL, threads=1)
    scenes = tddm.open_scenes(world["scenes"])
    for index in (0, 7):
        r = planner.plan(scenes[index])
        final, kept = engine_plan(world, index)
        assert np.array_equal(r["normalized"], final.reshape(r["normalized"].shape))
        assert list(r["kept_anchor"]) == kept
        assert r["poses"].shape == (80, 3) and r["trajectory"].shape == (80, 4)
        assert r["scores"].shape == (2, planner.anchors)


def test_sampler_overrides_and_threads_as_on_the_command_line(world):
    scene = tddm.open_scenes(world["scenes"])[3]
    one = tddm.Planner(MODEL, threads=1, cfg_scale=1.0, steps=3).plan(scene)
    final, _ = engine_plan(world, 3, "inference.cfg_scale=1.0", "inference.steps=3")
    assert np.array_equal(one["normalized"], final.reshape(one["normalized"].shape))
    two = tddm.Planner(MODEL, threads=2, cfg_scale=1.0, steps=3).plan(scene)
    assert np.array_equal(one["normalized"], two["normalized"])
    tddm.set_threads(1)
    with pytest.raises(tddm.Error, match="unknown key 'stpes'"):
        tddm.Planner(MODEL, stpes=3)


def test_plan_batch_is_plan_per_row(world):
    planner = tddm.Planner(MODEL)
    scenes = tddm.open_scenes(world["scenes"])
    rows = [scenes[i] for i in (1, 5)]
    batch = {k: np.stack([r[k] for r in rows]) for k, _ in tddm.scene_keys()}
    for got, row in zip(planner.plan_batch(batch), rows):
        assert np.array_equal(got["poses"], planner.plan(row)["poses"])


def test_build_scene_gives_what_tddm_scenes_writes(world):
    """The feature builder from Python against `tddm scenes` on the same scenario file (tddm generate's
    own scenes.h5 is built from the scenarios before they are stored, so it differs in the last bits)."""
    path = os.path.join(world["dir"], "scenes_cli.h5")
    subprocess.run([TDDM, "scenes", "--scenarios", world["scenarios"], "--out", path], check=True, stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL)
    scenarios = tddm.open_scenarios(world["scenarios"])
    scenes = tddm.open_scenes(path)
    checked = 0
    for i in range(0, len(scenes), 3):
        s = scenes[i]
        built = tddm.build_scene(scenarios, s["scenario_id"], s["frame_index"])
        for key, _ in tddm.scene_keys():
            assert np.array_equal(built[key], s[key]), key
        checked += 1
    assert checked >= 2


def constant_velocity(scene, ego):
    """The constant-velocity baseline in Python: the ego's speed along its heading, 8 s at 10 Hz."""
    t = 0.1 * np.arange(1, 81)
    d = ego["vx"] * t
    return np.stack([d, np.zeros_like(d), np.zeros_like(d)], 1)


def test_a_python_planner_scores_exactly_as_the_builtin(world):
    ours = tddm.simulate(constant_velocity, world["scenarios"], mode="nr")
    builtin = tddm.simulate("constant-velocity", world["scenarios"], mode="nr")
    assert ours["score"] == builtin["score"]
    assert ours["metrics"] == builtin["metrics"]
    out = os.path.join(world["dir"], "cv")
    subprocess.run([TDDM, "simulate", "--planner", "constant-velocity", "--scenarios", world["scenarios"], "--mode", "nr",
                    "--jobs", "1", "--out", out], check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    with open(os.path.join(out, "summary.json")) as f:
        assert json.load(f)["score"] == ours["score"]


def test_bad_input_raises_with_the_clis_message(world):
    with pytest.raises(tddm.Error, match="/no/such/model"):
        tddm.Planner("/no/such/model")
    planner = tddm.Planner(MODEL)
    scene = tddm.open_scenes(world["scenes"])[0]
    with pytest.raises(tddm.Error, match="unknown key 'lane'"):
        planner.plan({"lane": scene["lanes"]})
    bad = dict(scene)
    bad["lanes"] = bad["lanes"].copy()
    bad["lanes"][0, 0, 0] = np.nan
    with pytest.raises(tddm.Error, match="'lanes' value 0 is not finite"):
        planner.plan(bad)
    batch = {k: np.stack([scene[k]] * 2) for k, _ in tddm.scene_keys()}
    with pytest.raises(tddm.Error, match="Planner.plan_batch"):
        planner.plan(batch)
    with pytest.raises(tddm.Error, match="out of range"):
        tddm.open_scenes(world["scenes"])[10 ** 6]
    with pytest.raises(tddm.Error, match="unknown planner"):
        tddm.simulate("no-such-planner", world["scenarios"])
    with pytest.raises(tddm.Error, match="python planner"):
        tddm.simulate(lambda scene, ego: np.zeros((80, 2)), world["scenarios"], limit=1)
