#!/usr/bin/env python3
"""The tddm-hybrid settings measured on the dev split (NR): one row per run directory.

usage: hybrid_dev_table.py SUMMARY_DIR=LABEL ...
Prints markdown: score with its 95 % interval, comfort, drivable area, at-fault collisions, the
high_lateral_acceleration type, the share of calls returning a model proposal (wall times are left
out: these runs shared the machine with others; `tddm bench planners` measures latency).
"""
import json
import os
import sys


def main():
    print("| setting | dev NR [95 % interval] | comfort | drivable | no at-fault collision | high lateral acc. | model proposal chosen |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for arg in sys.argv[1:]:
        path, label = arg.split("=", 1)
        with open(os.path.join(path, "summary.json")) as f:
            s = json.load(f)
        m = s["metrics"]
        c = s.get("planner_counters")
        share = f"{c.get('model_chosen', 0) / c['calls']:.2f}" if c else "-"
        lo, hi = s["score_ci95"]
        hla = s["types"].get("high_lateral_acceleration", {}).get("score", float("nan"))
        print(f"| {label} | {s['score']:.2f} [{lo:.1f}, {hi:.1f}] | {m['ego_is_comfortable']:.3f} | "
              f"{m['drivable_area_compliance']:.3f} | {m['no_ego_at_fault_collisions']:.3f} | {hla:.1f} | {share} |")


if __name__ == "__main__":
    main()
