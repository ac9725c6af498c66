#!/usr/bin/env python3
"""Plan one scene with a model folder's ONNX graphs on ONNX Runtime (no torch, no engine in the loop).

    tools/plan_onnx.py MODEL_DIR --scenes FILE --index I     # features and noise from `tddm plan --trace`
    tools/plan_onnx.py MODEL_DIR --trace TRACE.h5            # a trace written before

encoder.onnx and denoiser.onnx (`tddm export-onnx MODEL_DIR`) run on ONNX Runtime's CPU provider; the
sampler runs here in host code, step for step infer/sampler.cpp: DPM-Solver++ on the logSNR grid,
top-score pruning after the first call, asymmetric temporal CFG with both paths in one call, and the
final fusion. The scene features (normalization, input rules) and the noise come from the engine's
`tddm plan --trace`, so a run compares like with like: the plan printed here against the engine's
plan for the same inputs and noise (`max |diff|` in metres; docs/deployment.md).
"""
import argparse
import json
import math
import os
import subprocess
import sys
import tempfile

import h5py
import numpy as np
import onnxruntime as ort

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from vp_schedule import VP, logsnr_grid  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCENE_KEYS = ["neighbor_agents_past", "static_objects", "lanes", "lanes_speed_limit", "lanes_has_speed_limit",
              "route_lanes", "ego_current_state"]


def f32(x):
    return np.asarray(x, dtype=np.float64).astype(np.float32)


class OnnxPlanner:
    def __init__(self, model_dir, threads=1):
        with open(os.path.join(model_dir, "onnx.json")) as f:
            self.meta = json.load(f)
        so = ort.SessionOptions()
        so.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
        so.intra_op_num_threads = threads
        so.inter_op_num_threads = 1
        # Two sessions, each with its own pool: spinning workers of the idle one would take the cores
        # from the running one (2x slower at 2 threads on 2 cores), so the workers sleep between runs.
        so.add_session_config_entry("session.intra_op.allow_spinning", "0")
        self.session_options = so
        providers = ["CPUExecutionProvider"]
        self.encoder = ort.InferenceSession(os.path.join(model_dir, self.meta["encoder"]["file"]), so, providers=providers)
        self.denoiser = ort.InferenceSession(os.path.join(model_dir, self.meta["denoiser"]["file"]), so, providers=providers)
        self.encoder_inputs = [i["name"] for i in self.meta["encoder"]["inputs"]]
        self.encoder_outputs = [o["name"] for o in self.meta["encoder"]["outputs"]]
        self.denoiser_inputs = [i["name"] for i in self.meta["denoiser"]["inputs"] if i["name"] not in ("x_t", "t")]
        m = self.meta["model"]
        self.G, self.N, self.M, self.T = m["groups"], m["segments"], m["anchors"], m["future"]
        self.anchors = np.asarray(self.meta["anchors_normalized"], dtype=np.float32).reshape(self.M, self.T, 4)
        sc = self.meta["schedule"]
        self.vp = VP(sc["beta_min"], sc["beta_max"])

    def encode(self, scene):
        """-> {output name: array}: tokens, key_mask, route and each block's cross-attention keys and values."""
        return dict(zip(self.encoder_outputs, self.encoder.run(None, {k: scene[k] for k in self.encoder_inputs})))

    def denoise(self, enc, x, t):
        """One decoder call on the encoder's outputs -> (x0 [B, rows, 80, 4], logits [B, rows])."""
        return self.denoiser.run(None, dict({k: enc[k] for k in self.denoiser_inputs}, x_t=x, t=t))

    def paths(self, o):
        return 2 if o["asymmetric_cfg"] and self.G >= 2 and self.G % 2 == 0 else 1

    def sample(self, enc, eps, opts):
        """eps [paths, M, 80, 4] -> (final [rows, 80, 4] normalized, kept anchors per path)."""
        o = dict(self.meta["sampler"], **opts)
        P, G, N, T, M = self.paths(o), self.G, self.N, self.T, self.M
        L = T // N
        grid = logsnr_grid(self.vp, o["t_max"], o["t_min"], o["steps"])
        far = np.array([P == 2 and (p // L) // (N // G) >= G // 2 for p in range(T)])
        farmask = np.broadcast_to(far[None, :, None], (1, T, 4))
        a0, s0 = self.vp.alpha(grid[0]), self.vp.sigma(grid[0])
        af, sf = self.vp.alpha(o["t_far"]), self.vp.sigma(o["t_far"])
        anc = self.anchors.astype(np.float64)
        x = []
        for path in range(P):
            held = farmask if path == 1 else np.zeros_like(farmask)
            x.append(f32(np.where(held, af, a0) * anc + np.where(held, sf, s0) * eps[path].astype(np.float64)))
        held_x = [v.copy() for v in x]
        held_kept, prev, last_x0, last_dir = [None] * P, [None] * P, [None] * P, [None] * P
        row_anchor, kept_anchor = [None] * P, [0] * P
        rows = M
        for i in range(o["steps"]):
            xin = np.concatenate(x, 0)[None]                                    # [1, P rows, 80, 4]
            t_in = np.empty((1, P * rows, G), dtype=np.float32)
            for path in range(P):
                for g in range(G):
                    t_in[0, path * rows:(path + 1) * rows, g] = o["t_far"] if path == 1 and g >= G // 2 else grid[i]
            x0_all, logits = self.denoise(enc, xin, t_in)
            x0_all, logits = x0_all[0], logits[0]
            kept = []
            for path in range(P):
                lg = logits[path * rows:(path + 1) * rows]
                best = int(np.argmax(lg))
                if o["shared_anchor"] and P == 2:
                    mean = 0.5 * (logits[:rows].astype(np.float64) + logits[rows:].astype(np.float64))
                    best = int(np.argmax(mean))
                kept.append(best)
                if i == 0:
                    kept_anchor[path] = best
            if i == 0:
                for path in range(P):
                    row_anchor[path] = [kept[path]]
                if o["keep"] != 1:
                    K = rows if o["keep"] == 0 else min(o["keep"], rows)
                    lg = logits[(P - 1) * rows:P * rows]
                    order = sorted(range(rows), key=lambda r: -lg[r])[:K]  # stable, as std::stable_sort
                    row_anchor = [order] * P
            kept_rows = len(row_anchor[0]) if i == 0 else rows
            x0 = []
            for path in range(P):
                pick = row_anchor[path] if i == 0 else list(range(rows))
                x0.append(x0_all[path * rows:(path + 1) * rows][pick])
                x[path] = x[path][pick]
                if i == 0:
                    held_kept[path] = held_x[path][pick]
            if o["fuse_every_step"] and P == 2:
                fused = f32(x0[0].astype(np.float64) + o["cfg_scale"] * (x0[1].astype(np.float64) - x0[0].astype(np.float64)))
                x0 = [fused, fused.copy()]
            for path in range(P):
                d = x0[path]
                if o["order"] >= 2 and i > 0 and prev[path] is not None:
                    h = self.vp.lam(grid[i + 1]) - self.vp.lam(grid[i])
                    r = (self.vp.lam(grid[i]) - self.vp.lam(grid[i - 1])) / h
                    d = f32((1.0 + 1.0 / (2.0 * r)) * x0[path].astype(np.float64) - (1.0 / (2.0 * r)) * prev[path].astype(np.float64))
                s, t = grid[i], grid[i + 1]
                h = self.vp.lam(t) - self.vp.lam(s)
                c_x, c_d = self.vp.sigma(t) / self.vp.sigma(s), -self.vp.alpha(t) * math.expm1(-h)
                x[path] = f32(c_x * x[path].astype(np.float64) + c_d * d.astype(np.float64))
                last_dir[path] = d
                if path == 1:
                    x[path] = np.where(farmask, held_kept[path], x[path])
                prev[path] = x0[path]
                last_x0[path] = x0[path]
            rows = kept_rows
        denoised = o["final"] == "denoised"
        finals = []
        for path in range(P):
            f = (last_dir[path] if denoised else x[path]).copy()
            if path == 1:
                if o["far_term"] == "prediction":
                    far_value = last_x0[path]
                elif denoised:
                    anchor_ids = [kept_anchor[path]] if o["keep"] == 1 else row_anchor[path]
                    far_value = self.anchors[anchor_ids]
                else:
                    far_value = held_kept[path]
                f = np.where(farmask, far_value, f)
            finals.append(f)
        final = finals[0]
        if P == 2:
            final = f32(finals[0].astype(np.float64) + o["cfg_scale"] * (finals[1].astype(np.float64) - finals[0].astype(np.float64)))
        return final, kept_anchor

    def to_metres(self, traj):
        """[.., 4] normalized -> [.., 3] (x, y, heading) in the ego frame."""
        n = self.meta["trajectory_normalization"]
        mean, std = np.asarray(n["mean"], np.float32), np.asarray(n["std"], np.float32)
        v = traj * std + mean
        return np.stack([v[..., 0], v[..., 1], np.arctan2(v[..., 3], v[..., 2])], -1)


def read_trace(path):
    with h5py.File(path, "r") as f:
        scene = {k: f["scene"][k][()].astype(np.float32) for k in SCENE_KEYS}
        eps = f["noise"][()].astype(np.float32)
        final = f["final"][()].astype(np.float32) if "final" in f else None
        opts = json.loads(f.attrs["sampler"]) if "sampler" in f.attrs else {}
    return scene, eps, final, opts


def engine_trace(tddm, model_dir, scenes, index, out, overrides):
    cmd = [tddm, "plan", "--model", model_dir, "--scenes", scenes, "--index", str(index), "--trace", out] + overrides
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("model", help="model folder with encoder.onnx, denoiser.onnx, onnx.json (tddm export-onnx)")
    ap.add_argument("--scenes", help="scene-tensor file: features and noise from `tddm plan --trace`")
    ap.add_argument("--index", type=int, default=0)
    ap.add_argument("--trace", help="a `tddm plan --trace` file instead of --scenes/--index")
    ap.add_argument("--tddm", default=os.path.join(ROOT, "build", "tddm"), help="the engine's binary (for --scenes)")
    ap.add_argument("--threads", type=int, default=1, help="ONNX Runtime intra-op threads")
    ap.add_argument("--tolerance", type=float, default=0.0, help="exit 1 when max |diff| to the engine's plan exceeds this (m)")
    ap.add_argument("--quiet", action="store_true", help="only the comparison line")
    ap.add_argument("overrides", nargs="*", help="inference.KEY=value, passed to tddm plan (the trace records the options)")
    a = ap.parse_args()
    for name in ("encoder.onnx", "denoiser.onnx", "onnx.json"):
        if not os.path.exists(os.path.join(a.model, name)):
            sys.exit("plan_onnx: %s: no %s (run `tddm export-onnx %s`)" % (a.model, name, a.model))
    trace = a.trace
    if trace is None:
        if not a.scenes:
            sys.exit("plan_onnx: give --scenes FILE [--index I] or --trace FILE")
        trace = os.path.join(tempfile.mkdtemp(prefix="plan_onnx_"), "trace.h5")
        engine_trace(a.tddm, a.model, a.scenes, a.index, trace, a.overrides)
    scene, eps, engine_final, opts = read_trace(trace)
    planner = OnnxPlanner(a.model, a.threads)
    final, kept = planner.sample(planner.encode(scene), eps, opts)
    plan = planner.to_metres(final[0])
    if not a.quiet:
        print("kept anchor %s; plan (x, y, heading) in the ego frame, every 10th of 80 waypoints:" % kept)
        for k in range(9, 80, 10):
            print("  %.1f s  %8.3f %8.3f %7.4f" % ((k + 1) * 0.1, plan[k, 0], plan[k, 1], plan[k, 2]))
    if engine_final is not None:
        ref = planner.to_metres(engine_final.reshape(final[0].shape))
        diff = float(np.abs(plan[:, :2] - ref[:, :2]).max())
        print("max |diff| to the engine's plan: %.3g m over %d waypoints" % (diff, plan.shape[0]))
        if a.tolerance > 0 and not diff <= a.tolerance:
            sys.exit(1)


if __name__ == "__main__":
    main()
