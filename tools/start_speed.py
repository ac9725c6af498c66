#!/usr/bin/env python3
"""Does a plan start at the ego's own speed? Open-loop plans grouped by the ego's current speed.

    python3 tools/start_speed.py PLANS_CSV [PLANS_CSV ...] [--scenarios ID,ID,...] [--by-scenario]

PLANS_CSV is the plans.csv that `tddm evaluate --out DIR` writes (every plan point beside the
expert's). Per bucket of the ego's current speed (the expert's first 0.1 s, so the speed the scene
tensors give the model), it prints the mean current speed, the plan's speed over its first 0.1 s,
the error at 2 s, and that error split along (x) and across (y) the ego's heading. A plan that
starts slower than the ego drives, and falls behind the expert by metres within 2 s, shows a start
speed below the current speed and a negative along-track error; diagnosis of issue 14 used it to
compare recorded scenes with generated ones (experiments/results/realdata_notes.md).
"""
import argparse
import csv
import math
import sys
from collections import defaultdict

BUCKETS = [(0.0, 0.3), (0.3, 2.0), (2.0, 5.0), (5.0, 10.0), (10.0, 100.0)]


def samples(path, keep):
    """(scenario, current speed, start speed, along error at 2 s, across error at 2 s) per sample."""
    points = defaultdict(dict)
    try:
        with open(path, newline="") as f:
            for row in csv.DictReader(f):
                if keep and row["scenario_id"] not in keep:
                    continue
                points[int(row["sample"])][round(float(row["t"]), 1)] = row
    except (OSError, KeyError, ValueError) as e:
        sys.exit(f"start_speed: {path}: {e}")
    for s, by_t in sorted(points.items()):
        if 0.1 not in by_t or 2.0 not in by_t:
            sys.exit(f"start_speed: {path}: sample {s} has no point at 0.1 s or 2.0 s")
        first, two = by_t[0.1], by_t[2.0]
        v0 = 10 * math.hypot(float(first["expert_x"]), float(first["expert_y"]))
        v_plan = 10 * math.hypot(float(first["plan_x"]), float(first["plan_y"]))
        yield (first["scenario_id"], v0, v_plan, float(two["plan_x"]) - float(two["expert_x"]),
               float(two["plan_y"]) - float(two["expert_y"]))


def row(name, group):
    n = len(group)
    if n == 0:
        return f"| {name} | 0 | - | - | - | - | - |"
    mean = lambda k: sum(g[k] for g in group) / n
    err = sum(math.hypot(g[3], g[4]) for g in group) / n
    return (f"| {name} | {n} | {mean(1):.2f} | {mean(2):.2f} | {err:.2f} | {mean(3):+.2f} | "
            f"{sum(abs(g[4]) for g in group) / n:.2f} |")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("plans", nargs="+")
    ap.add_argument("--scenarios", default="", help="only these scenario ids (comma-separated)")
    ap.add_argument("--by-scenario", action="store_true")
    args = ap.parse_args()
    keep = {s for s in args.scenarios.split(",") if s}
    for path in args.plans:
        group = list(samples(path, keep))
        print(f"\n{path}" + (f" (scenarios {args.scenarios})" if keep else ""))
        print("| current speed (m/s) | samples | current speed | start speed | error at 2 s (m) | along (m) | across, abs (m) |")
        print("| --- | --- | --- | --- | --- | --- | --- |")
        for lo, hi in BUCKETS:
            print(row(f"[{lo:g}, {hi:g})", [g for g in group if lo <= g[1] < hi]))
        if args.by_scenario:
            for sid in sorted({g[0] for g in group}):
                print(row(sid, [g for g in group if g[0] == sid]))
        print(row("all", group))


if __name__ == "__main__":
    main()
