#!/usr/bin/env python3
"""Which inputs does a model read? Open-loop figures on copies of a scenes file with one input edited.

    python3 tools/ablate_inputs.py --model models/tddm-world --scenes SCENES.h5 [--every 7] \
        [--variants none,speed0,no_limits,...] [--by scenario] [--tddm build/tddm]

Each variant copies the file, edits one key in every sample (the copy keeps the file's layout), runs
`tddm evaluate` on it and prints TDDM's ADE at 2 and 8 s and its collision rate, per variant (and per
scenario or type with --by). A model that ignores an input shows the same figures with it removed;
this is how diagnosis.md 5.5 found that model S ignored its own speed.
"""
import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile

try:
    import h5py
    import numpy as np
except ImportError as e:
    sys.exit(f"ablate_inputs: needs numpy and h5py ({e})")

LIMIT_KEYS = ["lanes_speed_limit", "lanes_has_speed_limit", "route_lanes_speed_limit", "route_lanes_has_speed_limit"]


def zero(*keys):
    def edit(f):
        for k in keys:
            f[k][...] = 0
    return edit


def scale_speed(k):
    def edit(f):
        e = f["ego_current_state"][:]
        e[:, 4:6] *= k
        f["ego_current_state"][...] = e
    return edit


def zero_state(lo, hi):
    """Columns lo..hi-1 of the ego's current state set to 0 (6-7: acceleration, 8-9: steering and yaw rate)."""
    def edit(f):
        e = f["ego_current_state"][:]
        e[:, lo:hi] = 0
        f["ego_current_state"][...] = e
    return edit


def drop_pedestrians(f):
    past, fut = f["neighbor_agents_past"][:], f["neighbor_agents_future"][:]
    walking = (past[:, :, -1, 9] > 0) | (past[:, :, -1, 10] > 0)  # one-hot pedestrian or bicycle now
    past[walking], fut[walking] = 0, 0
    f["neighbor_agents_past"][...], f["neighbor_agents_future"][...] = past, fut


def keep_lanes(n):
    def edit(f):
        for k in ("lanes", "lanes_speed_limit", "lanes_has_speed_limit"):
            v = f[k][:]
            v[:, n:] = 0
            f[k][...] = v
    return edit


VARIANTS = {
    "none": lambda f: None,
    "speed0": scale_speed(0.0),
    "speed_x1.5": scale_speed(1.5),
    "speed_x10": scale_speed(10.0),
    "accel0": zero_state(6, 8),
    "yaw0": zero_state(8, 10),
    "no_limits": zero(*LIMIT_KEYS),
    "no_agents": zero("neighbor_agents_past", "neighbor_agents_future"),
    "no_pedestrians": drop_pedestrians,
    "no_static": zero("static_objects"),
    "no_route": zero("route_lanes", "route_lanes_speed_limit", "route_lanes_has_speed_limit"),
    "no_lanes": zero("lanes", "lanes_speed_limit", "lanes_has_speed_limit"),
    "lanes_30": keep_lanes(30),
}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model", required=True)
    ap.add_argument("--scenes", required=True)
    ap.add_argument("--every", type=int, default=1)
    ap.add_argument("--variants", default=",".join(VARIANTS))
    ap.add_argument("--by", choices=["type", "scenario"], default="type")
    ap.add_argument("--tddm", default="build/tddm")
    args = ap.parse_args()
    names = [v for v in args.variants.split(",") if v]
    unknown = [v for v in names if v not in VARIANTS]
    if unknown:
        sys.exit(f"ablate_inputs: unknown variant '{unknown[0]}' (known: {', '.join(VARIANTS)})")
    if not os.path.exists(args.scenes):
        sys.exit(f"{args.scenes}: no such file")
    print(f"| variant | ADE 2s | ADE 8s | collision | per {args.by}: ADE 2s |\n|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for name in names:
            copy = os.path.join(tmp, "scenes.h5")
            shutil.copy(args.scenes, copy)
            with h5py.File(copy, "r+") as f:
                VARIANTS[name](f)
            out = os.path.join(tmp, name)
            run = subprocess.run([args.tddm, "evaluate", "--model", args.model, "--scenes", copy, "--every", str(args.every),
                                  "--by", args.by, "--out", out], capture_output=True, text=True)
            if run.returncode != 0:
                sys.exit(f"ablate_inputs: tddm evaluate failed on variant {name}: {run.stderr.strip().splitlines()[-1:]}")
            rows = json.load(open(os.path.join(out, "open_loop.json")))["tddm"]
            a = rows["all"]
            per = " ".join(f"{k}: {v['ade_2s']:.2f}" for k, v in sorted(rows.items()) if k != "all")
            print(f"| {name} | {a['ade_2s']:.3f} | {a['ade_8s']:.3f} | {a['collision_rate']:.3f} | {per} |")
            os.remove(copy)


if __name__ == "__main__":
    main()
