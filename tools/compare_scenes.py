#!/usr/bin/env python3
"""Feature-by-feature comparison of two scene-tensor files (recorded against generated).

    python3 tools/compare_scenes.py --a runs/tddm_eval/realdata/scenes.h5 --a-name recorded \
        --b cache/world/world-201-140/scenes.h5 --b-name generated --out experiments/results/realdata

Writes one SVG of side-by-side histograms per feature group (lanes, limits and lights, route, agents,
ego) into --out and prints a markdown table of medians and shares (what experiments/results/realdata.md
quotes). --a-scenes keeps only the samples of the named scenarios (comma-separated), so the scenes
used to choose a change and those held out can be compared separately.
"""
import argparse
import os
import sys

try:
    import h5py
    import numpy as np
    import matplotlib
    matplotlib.use("Agg")
    matplotlib.rcParams["svg.fonttype"] = "none"  # text as text: smaller files
    matplotlib.rcParams["svg.hashsalt"] = "tddm"  # fixed element ids: the same data give the same file
    import matplotlib.pyplot as plt
except ImportError as e:
    sys.exit(f"compare_scenes: needs numpy, h5py and matplotlib ({e})")

MAX_SAMPLES = 3000  # evenly spaced samples per file: enough for a histogram


def load(path, scenes=None):
    if not os.path.exists(path):
        sys.exit(f"{path}: no such file")
    with h5py.File(path, "r") as f:
        if f.attrs.get("format", b"") not in (b"tddm.scenes", "tddm.scenes"):
            sys.exit(f"{path}: not a tddm scenes file (attribute 'format')")
        ids = f["scenario_id"].asstr()[:]
        rows = np.arange(len(ids))
        if scenes:
            rows = rows[np.isin(ids, scenes)]
            if len(rows) == 0:
                sys.exit(f"{path}: none of the scenarios {scenes}")
        rows = rows[np.linspace(0, len(rows) - 1, min(len(rows), MAX_SAMPLES)).astype(int)]
        rows = np.unique(rows)
        keys = ["ego_current_state", "ego_agent_future", "neighbor_agents_past", "static_objects", "lanes",
                "lanes_speed_limit", "lanes_has_speed_limit", "route_lanes"]
        return {k: f[k][rows] for k in keys}


def features(d):
    """name -> 1-D array of values (one per sample, lane, point or agent as the name says)."""
    out = {}
    lanes = d["lanes"]
    lane_ok = np.abs(lanes[..., :8]).sum(axis=(2, 3)) > 0  # [N, 70]
    out["lanes per sample"] = lane_ok.sum(1)
    pts = lanes[lane_ok]  # [L, 20, 12]
    step = np.linalg.norm(pts[:, :-1, 2:4], axis=-1)
    out["lane point spacing (m)"] = step[step > 0]
    out["lane length (m)"] = step.sum(1)
    out["left half width (m)"] = np.linalg.norm(pts[:, :, 4:6], axis=-1).ravel()
    out["right half width (m)"] = np.linalg.norm(pts[:, :, 6:8], axis=-1).ravel()
    has = d["lanes_has_speed_limit"][..., 0][lane_ok]
    out["lanes with a known limit (share per sample)"] = (d["lanes_has_speed_limit"][..., 0] * lane_ok).sum(1) / np.maximum(lane_ok.sum(1), 1)
    out["known limits (m/s)"] = d["lanes_speed_limit"][..., 0][lane_ok][has > 0]
    light = pts[:, :, 8:12].reshape(-1, 4)
    out["light state (0 green, 1 yellow, 2 red, 3 unknown)"] = np.argmax(light, axis=1)[light.sum(1) > 0]
    route = d["route_lanes"]
    route_ok = np.abs(route[..., :8]).sum(axis=(2, 3)) > 0
    out["route lanes per sample"] = route_ok.sum(1)
    rstep = np.linalg.norm(route[..., :-1, 2:4], axis=-1).sum(-1)
    out["route length per sample (m)"] = (rstep * route_ok).sum(1)
    # Does the route follow the expert: the distance of its 4 s and 8 s poses to the nearest route point.
    fut = d["ego_agent_future"]
    for t, name in ((39, "4 s"), (79, "8 s")):
        p = fut[:, t, :2]
        rp = route[..., :2].reshape(len(route), -1, 2)
        valid = np.repeat(route_ok, route.shape[2], axis=1)
        dist = np.where(valid, np.linalg.norm(rp - p[:, None], axis=-1), np.inf).min(1)
        out[f"expert at {name} to the route (m)"] = dist[np.isfinite(dist)]
    nb = d["neighbor_agents_past"]
    cur = nb[:, :, -1, :]
    ok = np.abs(cur).sum(-1) > 0
    out["agents per sample"] = ok.sum(1)
    a = cur[ok]
    out["agent type (0 vehicle, 1 pedestrian, 2 bicycle)"] = np.argmax(a[:, 8:11], axis=1)
    out["agent speed (m/s)"] = np.hypot(a[:, 4], a[:, 5])
    out["agent length (m)"] = a[:, 7]
    out["agent width (m)"] = a[:, 6]
    past_ok = np.abs(nb[..., :8]).sum(-1) > 0  # per frame, for agents present now
    out["agent frames observed (of 21)"] = past_ok[ok].sum(-1)
    out["static objects per sample"] = (np.abs(d["static_objects"]).sum(-1) > 0).sum(1)
    e = d["ego_current_state"]
    out["ego speed (m/s)"] = e[:, 4]
    out["ego longitudinal acceleration (m/s^2)"] = e[:, 6]
    out["ego lateral acceleration (m/s^2)"] = e[:, 7]
    out["ego yaw rate (rad/s)"] = e[:, 9]
    out["expert distance in 8 s (m)"] = np.linalg.norm(fut[:, 79, :2], axis=-1)
    return out


GROUPS = {
    "lanes": ["lanes per sample", "lane point spacing (m)", "lane length (m)", "left half width (m)", "right half width (m)"],
    "limits_lights": ["lanes with a known limit (share per sample)", "known limits (m/s)",
                      "light state (0 green, 1 yellow, 2 red, 3 unknown)"],
    "route": ["route lanes per sample", "route length per sample (m)", "expert at 4 s to the route (m)",
              "expert at 8 s to the route (m)"],
    "agents": ["agents per sample", "agent type (0 vehicle, 1 pedestrian, 2 bicycle)", "agent speed (m/s)", "agent length (m)",
               "agent width (m)", "agent frames observed (of 21)", "static objects per sample"],
    "ego": ["ego speed (m/s)", "ego longitudinal acceleration (m/s^2)", "ego lateral acceleration (m/s^2)", "ego yaw rate (rad/s)",
            "expert distance in 8 s (m)"],
}


def plot(group, names, fa, fb, label_a, label_b, path):
    fig, axes = plt.subplots(1, len(names), figsize=(3.2 * len(names), 2.6))
    for ax, name in zip(np.atleast_1d(axes), names):
        a, b = fa[name], fb[name]
        both = np.concatenate([a, b]) if len(a) + len(b) else np.zeros(1)
        lo, hi = np.percentile(both, [0.5, 99.5]) if len(both) else (0, 1)
        if hi <= lo:
            hi = lo + 1
        bins = np.linspace(lo, hi, 31)
        for v, lab in ((a, label_a), (b, label_b)):
            if len(v):
                ax.hist(np.clip(v, lo, hi), bins=bins, density=True, histtype="step", linewidth=1.5, label=lab)
        ax.set_title(name, fontsize=8)
        ax.tick_params(labelsize=7)
    np.atleast_1d(axes)[0].legend(fontsize=7)
    fig.suptitle(group, fontsize=9)
    fig.tight_layout()
    tmp = path + ".tmp.svg"
    fig.savefig(tmp, format="svg", metadata={"Date": None})
    plt.close(fig)
    os.replace(tmp, path)


def summary(v):
    if len(v) == 0:
        return "-"
    p5, p50, p95 = np.percentile(v, [5, 50, 95])
    return f"{p50:.2f} [{p5:.2f}, {p95:.2f}]"


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--a", required=True)
    ap.add_argument("--a-name", default="recorded")
    ap.add_argument("--a-scenes", default="", help="comma-separated scenario ids of --a to keep")
    ap.add_argument("--b", required=True)
    ap.add_argument("--b-name", default="generated")
    ap.add_argument("--out", required=True, help="folder for the SVGs")
    ap.add_argument("--prefix", default="", help="file-name prefix of the SVGs")
    args = ap.parse_args()
    fa = features(load(args.a, [s for s in args.a_scenes.split(",") if s]))
    fb = features(load(args.b))
    os.makedirs(args.out, exist_ok=True)
    print(f"| feature | {args.a_name}: median [5 %, 95 %] | {args.b_name}: median [5 %, 95 %] |\n|---|---|---|")
    for group, names in GROUPS.items():
        plot(group, names, fa, fb, args.a_name, args.b_name, os.path.join(args.out, f"{args.prefix}{group}.svg"))
        for name in names:
            print(f"| {name} | {summary(fa[name])} | {summary(fb[name])} |")


if __name__ == "__main__":
    main()
