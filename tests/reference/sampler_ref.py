#!/usr/bin/env python3
"""TDDM's sampler in PyTorch, step for step the algorithm of infer/sampler.cpp: DPM-Solver++ (data
prediction, first step first order, then second-order multistep) on a logSNR-uniform grid, top-score
pruning after every call with the history gathered to the kept anchor, asymmetric temporal CFG with
both paths in one batched forward, one fusion of the final trajectories.
"""
import math
import os
import sys

import numpy as np
import torch

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))), "tools"))
from vp_schedule import VP, logsnr_grid  # noqa: E402,F401


DEFAULTS = {"steps": 2, "order": 2, "t_max": 1.0, "t_min": 1e-3, "t_far": 1e-3, "cfg_scale": 1.25,
            "asymmetric_cfg": True, "fuse_every_step": False, "shared_anchor": False, "far_term": "prediction",
            "final": "denoised", "seed": 0}


@torch.no_grad()
def sample(model, scene, anchors, opts, eps, forced_kept=None):
    """scene: dict of normalized [1, ...] tensors; anchors [M, 80, 4] normalized; eps: list per path of
    [M, 80, 4]. Returns (final [80, 4], per-path finals, calls), calls: list of dicts (x, t, x0, logits, kept)."""
    o = dict(DEFAULTS, **opts)
    c = model.cfg
    G, N = c["decoder"]["groups"], c["decoder"]["segments"]
    L, T = c["future"] // N, c["future"]
    M = anchors.shape[0]
    P = 2 if (o["asymmetric_cfg"] and G >= 2 and G % 2 == 0) else 1
    vp = VP()
    grid = logsnr_grid(vp, o["t_max"], o["t_min"], o["steps"])
    far = torch.zeros(T, dtype=torch.bool)
    if P == 2:
        far = torch.tensor([((p // L) // (N // G)) >= G // 2 for p in range(T)])
    tokens, mask, route = model.encode(scene)
    cache = model.decoder.precompute(tokens)
    a0, s0 = vp.alpha(grid[0]), vp.sigma(grid[0])
    af, sf = vp.alpha(o["t_far"]), vp.sigma(o["t_far"])
    xs = []
    for path in range(P):
        x = a0 * anchors + s0 * eps[path]
        if path == 1:
            held = af * anchors + sf * eps[path]
            x[:, far] = held[:, far]
        xs.append(x)
    held_all = [x.clone() for x in xs]
    held_kept, prev, last, last_d = [None] * P, [None] * P, [None] * P, [None] * P
    calls = []
    rows = M
    for i in range(o["steps"]):
        xin = torch.cat(xs, dim=0)[None]  # [1, P rows, 80, 4]
        tin = torch.full((P, rows, G), grid[i])
        if P == 2:
            tin[1, :, G // 2:] = o["t_far"]
        traj, logits = model.decoder(tokens, mask, route, cache, xin, tin.reshape(1, P * rows, G))
        S = L + 1
        x0 = traj[0].reshape(P * rows, N, S, 4)[:, :, 1:, :].reshape(P * rows, T, 4)
        lg = logits[0].reshape(P, rows)
        kept = []
        for path in range(P):
            best = int(torch.argmax(lg[path]))
            if o["shared_anchor"] and P == 2:
                best = int(torch.argmax(lg.mean(dim=0)))
            if forced_kept is not None and i == 0:
                best = int(forced_kept[path])
            kept.append(best)
        calls.append({"x": xin[0].clone(), "t": tin.reshape(P * rows, G).clone(), "x0": x0.clone(), "logits": logits[0].clone(),
                      "kept": kept})
        x0k = [x0[path * rows + kept[path]].clone() for path in range(P)]
        xs = [xs[path][kept[path]].clone() for path in range(P)]
        if i == 0:
            held_kept = [held_all[path][kept[path]].clone() for path in range(P)]
        if o["fuse_every_step"] and P == 2:
            f = x0k[0] + o["cfg_scale"] * (x0k[1] - x0k[0])
            x0k = [f.clone(), f.clone()]
        s, t = grid[i], grid[i + 1]
        h = vp.lam(t) - vp.lam(s)
        for path in range(P):
            d = x0k[path]
            if o["order"] >= 2 and i > 0:
                h_prev = vp.lam(grid[i]) - vp.lam(grid[i - 1])
                r = h_prev / h
                d = (1 + 1 / (2 * r)) * x0k[path] - (1 / (2 * r)) * prev[path]
            xs[path] = (vp.sigma(t) / vp.sigma(s)) * xs[path] - vp.alpha(t) * math.expm1(-h) * d
            if path == 1:
                xs[path][far] = held_kept[path][far]
            prev[path], last[path], last_d[path] = x0k[path], x0k[path], d.clone()
        xs = [x[None] for x in xs]
        rows = 1
    finals = []
    denoised = o["final"] == "denoised"
    for path in range(P):
        f = last_d[path].clone() if denoised else xs[path][0].clone()
        if path == 1 and o["far_term"] == "prediction":
            f[far] = last[path][far]
        elif path == 1 and denoised:
            f[far] = anchors[calls[0]["kept"][path]][far]
        finals.append(f)
    final = finals[0] if P == 1 else finals[0] + o["cfg_scale"] * (finals[1] - finals[0])
    return final, finals, calls
