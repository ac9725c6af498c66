#!/usr/bin/env python3
"""How well a set of trajectory anchors covers the expert futures of a scenes file, per scenario type:
the nearest anchor's ADE and FDE (L2 over the 80 (x, y) points, as the training label is chosen), and
for turning futures (|final heading| > 60 degrees) the nearest anchor's final heading.

usage: anchor_coverage.py ANCHORS.h5 SCENES.h5 [--every K]
"""
import argparse
import collections

import h5py
import numpy as np


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("anchors")
    ap.add_argument("scenes")
    ap.add_argument("--every", type=int, default=1, help="use every K-th sample")
    a = ap.parse_args()
    with h5py.File(a.anchors) as f:
        anchors = f["anchors"][:]  # [M, 80, 4] metres: x, y, cos, sin
    with h5py.File(a.scenes) as f:
        fut = f["ego_agent_future"][:: a.every]  # [S, 80, 3]
        types = [t.decode() if isinstance(t, bytes) else str(t) for t in f["scenario_type"][:: a.every]]
    xy, axy = fut[:, :, :2], anchors[:, :, :2]
    d2 = ((xy[:, None] - axy[None]) ** 2).sum(-1).sum(-1)  # [S, M]
    k = d2.argmin(1)
    err = np.linalg.norm(xy - axy[k], axis=-1)  # [S, 80]
    final_h = np.degrees(fut[:, -1, 2])
    anchor_h = np.degrees(np.arctan2(anchors[:, -1, 3], anchors[:, -1, 2]))[k]
    rows = collections.defaultdict(list)
    for i, t in enumerate(types):
        rows[t].append(i)
        rows["all"].append(i)
    print(f"{len(types)} samples of {a.scenes}; {len(anchors)} anchors of {a.anchors}\n")
    print("| type | samples | nearest-anchor ADE | FDE | turning samples | their final heading (median abs) | nearest anchor's (median abs) |")
    print("|---|---|---|---|---|---|---|")
    for t in sorted(rows, key=lambda s: (s != "all", s)):
        idx = np.array(rows[t])
        turn = idx[np.abs(final_h[idx]) > 60]
        th = f"{np.median(np.abs(final_h[turn])):.0f}" if len(turn) else "-"
        ah = f"{np.median(np.abs(anchor_h[turn])):.0f}" if len(turn) else "-"
        print(f"| {t} | {len(idx)} | {err[idx].mean():.2f} | {err[idx, -1].mean():.2f} | {len(turn)} | {th} | {ah} |")


if __name__ == "__main__":
    main()
