#!/usr/bin/env python3
"""The PyTorch reference model on the same config, batch and occupancy as `tddm bench model`: training
step (forward + L1 + BCE + backward) and batch-1 forward latency, with 1 and 2 threads.
Writes JSON (--out) with the torch version and BLAS it used; `tddm bench model --torch` merges it in.
    .venv/bin/python tests/reference/bench_ref.py --config configs/model/paper.json --batch 32
"""
import argparse
import json
import os
import sys
import time

import numpy as np
import torch
import torch.nn.functional as F

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from tddm_ref import TDDM  # noqa: E402


def random_scene(B, agents, statics, lanes, gen):
    u = lambda *s: torch.tensor(gen.uniform(-1, 1, size=s), dtype=torch.float32)
    a = torch.zeros(B, 32, 21, 11)
    a[:, :agents, :, :8] = u(B, agents, 21, 8)
    a[:, :agents, :, 8] = 1
    s = torch.zeros(B, 5, 10)
    s[:, :statics, :6] = u(B, statics, 6)
    s[:, :statics, 6] = 1
    ln = torch.zeros(B, 70, 20, 12)
    ln[:, :lanes, :, :8] = u(B, lanes, 20, 8)
    ln[:, :lanes, :, 11] = 1
    speed = torch.zeros(B, 70, 1)
    has = torch.zeros(B, 70, 1)
    speed[:, :lanes] = u(B, lanes, 1)
    has[:, :lanes] = 1
    route = torch.zeros(B, 25, 20, 12)
    route[:, : min(lanes, 25)] = ln[:, : min(lanes, 25)]
    ego = torch.zeros(B, 10)
    return {"neighbor_agents_past": a, "static_objects": s, "lanes": ln, "lanes_speed_limit": speed,
            "lanes_has_speed_limit": has, "route_lanes": route, "ego_current_state": ego}


def median_time(fn, reps, min_batch_s):
    fn()
    iters = 1
    while True:
        t = time.perf_counter()
        for _ in range(iters):
            fn()
        if time.perf_counter() - t >= min_batch_s or iters >= 1 << 16:
            break
        iters *= 2
    times = []
    for _ in range(reps):
        t = time.perf_counter()
        for _ in range(iters):
            fn()
        times.append((time.perf_counter() - t) / iters)
    return float(np.median(times))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--config", required=True)
    ap.add_argument("--batch", type=int, default=32)
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    with open(args.config) as f:
        cfg = json.load(f)
    cfg.pop("include", None)
    gen = np.random.default_rng(0)
    torch.manual_seed(0)
    model = TDDM(cfg)
    c = model.cfg
    M, G = c["decoder"]["anchors"], c["decoder"]["groups"]
    P = c["decoder"]["segments"] * (c["future"] // c["decoder"]["segments"] + 1)
    B = args.batch
    scene = random_scene(B, 20, 3, 40, gen)
    single = random_scene(1, 20, 3, 40, gen)
    noisy = torch.randn(B, M, c["future"], 4)
    t = torch.rand(B, M, G) * 0.999 + 1e-3
    target = torch.randn(B, 1, P, 4)
    best = torch.randint(0, M, (B,))
    labels = F.one_hot(best, M).float()
    opt_params = list(model.parameters())

    def step():
        model.train()
        for p in opt_params:
            p.grad = None
        traj, logits = model(scene, noisy, t)
        chosen = torch.gather(traj, 1, best.view(B, 1, 1, 1).expand(B, 1, P, 4))
        loss = F.l1_loss(chosen, target) + F.binary_cross_entropy_with_logits(logits, labels)
        loss.backward()

    def forward1():
        model.eval()
        with torch.no_grad():
            model(single, noisy[:1], t[:1])

    rows = []
    for threads in (1, 2):
        torch.set_num_threads(threads)
        s = median_time(step, 5, 0.2)
        lat = median_time(forward1, 7, 0.1)
        rows.append({"threads": threads, "step_ms": s * 1e3, "samples_per_s": B / s, "latency_ms": lat * 1e3})
        print("torch %d thread(s): step %.1f ms (%.1f samples/s), batch-1 forward %.2f ms" %
              (threads, s * 1e3, B / s, lat * 1e3), file=sys.stderr)
    result = {"torch": torch_blas(), "config": args.config, "batch": B, "rows": rows,
              "torch_config": torch.__config__.show()}
    write_result(result, args.out)


def torch_blas():
    """The torch version and the BLAS it was built with: "2.16.0/MKL"."""
    config_text = torch.__config__.show()
    blas = "MKL" if "Math Kernel Library" in config_text else ("OpenBLAS" if "OpenBLAS" in config_text else "unknown")
    return "%s/%s" % (torch.__version__, blas)


def write_result(result, out):
    """The JSON the C++ side reads: to the --out file, else to stdout."""
    if out:
        with open(out, "w") as f:
            json.dump(result, f, indent=1)
    else:
        print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
