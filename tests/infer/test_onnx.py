#!/usr/bin/env python3
"""ONNX export (issue 17): for the small and the paper config, every switch preset id1..id6 and the
decoder's other structures (sequence layout, cross-anchor attention, four groups with the ego token), a
model trained a few steps by the CLI is exported with `tddm export --onnx`; the graphs must pass
onnx.checker (when onnx is installed), load in ONNX Runtime, and reproduce the engine on the same
inputs and noise: each first decoder call's data estimate and logits within 1e-4 of their scale, every planned
waypoint within 1e-4 m (tools/plan_onnx.py's host loop), for several scenes and sampler variants;
the batch and anchor axes are dynamic. Skips (77) without onnxruntime."""
import os
import subprocess
import sys
import tempfile

try:
    import numpy as np
    import onnxruntime  # noqa: F401
except ImportError:
    print("skipping: onnxruntime not installed (tools/setup.sh installs it)")
    sys.exit(77)

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, "tools"))
import plan_onnx  # noqa: E402

TOL_M = 1e-4
PRESETS = [("small", "configs/train/small.json", []), ("paper", "configs/train/paper.json", [])] + [
    ("id%d" % i, "configs/ablation/id%d.json" % i, []) for i in range(1, 7)] + [
    # The decoder's other structures: per-group modulation rows, attention across anchors, more groups.
    ("sequence layout", "configs/train/small.json", ["model.decoder.layout=sequence"]),
    ("cross-anchor attention", "configs/train/small.json", ["model.decoder.cross_anchor_attention=true"]),
    ("4 groups, ego token", "configs/train/small.json", ["model.decoder.groups=4", "model.decoder.segments=8",
                                                        "model.encoder.ego_state_token=true"])]
# Sampler variants beside the defaults, run on the small model (inference.KEY=value).
VARIANTS = [["inference.fuse_every_step=true"], ["inference.final=state", "inference.far_term=anchor"],
            ["inference.shared_anchor=true", "inference.steps=3"], ["inference.far_term=anchor"]]
failures = []


def run(*cmd):
    subprocess.run(list(cmd), check=True, cwd=ROOT, stdout=subprocess.DEVNULL)


def check(ok, what):
    print(("ok    " if ok else "FAIL  ") + what)
    if not ok:
        failures.append(what)


def first_call(planner, enc, trace_path, opts):
    """The engine's first decoder call (inputs and outputs from the trace) against denoiser.onnx."""
    import h5py
    with h5py.File(trace_path, "r") as f:
        x, x0, logits = (f["calls/0/" + k][()] for k in ("x", "x0", "logits"))
    o = dict(planner.meta["sampler"], **opts)
    P, G, M = planner.paths(o), planner.G, planner.M
    grid = plan_onnx.logsnr_grid(planner.vp, o["t_max"], o["t_min"], o["steps"])
    t = np.full((1, P * M, G), grid[0], dtype=np.float32)
    if P == 2:
        t[0, M:, G // 2:] = o["t_far"]
    got_x0, got_logits = planner.denoise(enc, x[None].astype(np.float32), t)
    # Relative to the values' scale: float32 keeps about 7 digits, and a few steps at lr 1e-2 leave the
    # paper config's logits in the tens.
    scale = lambda v: max(1.0, float(np.abs(v).max()))
    return (float(np.abs(got_x0[0] - x0).max()) / scale(x0), float(np.abs(got_logits[0] - logits).max()) / scale(logits))


def check_model(tddm, name, model, scenes, indices, overrides=()):
    trace = os.path.join(os.path.dirname(model), "trace.h5")
    planner = plan_onnx.OnnxPlanner(model)
    for index in indices:
        run(tddm, "plan", "--model", model, "--scenes", scenes, "--index", str(index), "--trace", trace, *overrides)
        scene, eps, engine_final, opts = plan_onnx.read_trace(trace)
        enc = planner.encode(scene)
        dx0, dlogit = first_call(planner, enc, trace, opts)
        final, _ = planner.sample(enc, eps, opts)
        plan = planner.to_metres(final[0])
        ref = planner.to_metres(engine_final.reshape(final[0].shape))
        d = float(np.abs(plan[:, :2] - ref[:, :2]).max())
        tag = "%s sample %d %s" % (name, index, " ".join(overrides))
        check(dx0 <= 1e-4 and dlogit <= 1e-4, "%s: first call x0 %.2g, logits %.2g (relative)" % (tag, dx0, dlogit))
        check(d <= TOL_M, "%s: plan max |diff| %.2g m" % (tag, d))
    return planner


def check_dynamic_axes(planner, scenes_trace):
    """Batch 3 through the encoder and 7 anchors through the denoiser: each row as when alone."""
    scene, _, _, _ = plan_onnx.read_trace(scenes_trace)
    one = planner.encode(scene)
    three = planner.encode({k: np.concatenate([v] * 3, 0) for k, v in scene.items()})
    d_enc = max(float(np.abs(three[k][1:2] - one[k]).max()) for k in one)
    rng = np.random.default_rng(0)
    x = rng.standard_normal((1, 7, 80, 4)).astype(np.float32)
    t = np.full((1, 7, planner.G), 0.5, dtype=np.float32)
    x0_7, lg_7 = planner.denoise(one, x, t)
    x0_1, lg_1 = planner.denoise(one, x[:, 3:4], t[:, 3:4])
    d_dec = max(float(np.abs(x0_7[:, 3:4] - x0_1).max()), float(np.abs(lg_7[:, 3:4] - lg_1).max()))
    check(d_enc <= 1e-5 and d_dec <= 1e-5, "dynamic axes: batch 3 vs 1 %.2g, 7 anchors vs 1 %.2g" % (d_enc, d_dec))


def main():
    tddm = sys.argv[1]
    tmp = tempfile.mkdtemp(prefix="tddm_onnx_")
    world = os.path.join(tmp, "world")
    run(tddm, "generate", "--out", world, "--scenarios", "14", "--seed", "3", "--jobs", "2")
    scenes = os.path.join(world, "scenes.h5")
    try:
        import onnx
    except ImportError:
        onnx = None
    for name, config, extra in PRESETS:
        run_dir, model = os.path.join(tmp, name, "run"), os.path.join(tmp, name, "model")
        # A few steps at a high rate and without EMA, so that the zero-initialized adaLN and output
        # layers have moved and the anchors' scores differ.
        run(tddm, "train", "--config", config, "--out", run_dir, "steps=4", "batch_size=4", 'data.train=["%s"]' % scenes,
            "data.val=[]", "data.generate.val_scenarios=0", "log.val_every=4", "log.every=4", "data.val_samples=8",
            "log.progress=false", "optimizer.ema_decay=0", "optimizer.lr=0.01", "optimizer.warmup_steps=0",
            "shards=1", "data.workers=1", *extra)
        run(tddm, "export", "--run", run_dir, "--out", model, "--onnx")
        if onnx is not None:
            for g in ("encoder.onnx", "denoiser.onnx"):
                onnx.checker.check_model(onnx.load(os.path.join(model, g)), full_check=True)
        planner = check_model(tddm, name, model, scenes, [0, 9, 23])
        if name == "small":
            for v in VARIANTS:
                check_model(tddm, name, model, scenes, [9], v)
            check_dynamic_axes(planner, os.path.join(tmp, name, "trace.h5"))
    print("%d failures" % len(failures))
    sys.exit(1 if failures else 0)


if __name__ == "__main__":
    main()
