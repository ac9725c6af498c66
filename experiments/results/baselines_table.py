#!/usr/bin/env python3
"""Tables of the baseline runs made by make_baselines.sh: reads WORK/<split>/<planner>-<mode>/summary.json
and WORK/splits/<split>/split.json, prints experiments/results/baselines.md (markdown) to stdout."""
import json
import os
import sys

SPLITS = ["val14", "test14-random", "test14-hard"]
PLANNERS = ["log-replay", "constant-velocity", "idm", "pdm-closed"]
MODES = ["nr", "r"]
METRICS = ["no_ego_at_fault_collisions", "drivable_area_compliance", "driving_direction_compliance",
           "ego_is_making_progress", "ego_progress_along_expert_route", "time_to_collision_within_bound",
           "speed_limit_compliance", "ego_is_comfortable"]
TYPES = ["starting_left_turn", "starting_right_turn", "starting_straight_traffic_light_intersection_traversal",
         "stopping_with_lead", "high_lateral_acceleration", "high_magnitude_speed", "low_magnitude_speed",
         "traversing_pickup_dropoff", "waiting_for_pedestrian_to_cross", "behind_long_vehicle",
         "stationary_in_traffic", "near_multiple_vehicles", "changing_lane", "following_lane_with_lead"]
NOTE = os.environ.get("BASELINES_NOTE", "")  # about the machine the times were taken on
SHORT = ["collisions", "drivable", "direction", "making progress", "progress", "TTC", "speed limit", "comfort"]


def load(work, split, planner, mode):
    path = os.path.join(work, split, f"{planner}-{mode}", "summary.json")
    try:
        with open(path) as f:
            return json.load(f)
    except FileNotFoundError:
        sys.exit(f"baselines_table: missing {path} (run make_baselines.sh)")


def main():
    if len(sys.argv) != 2:
        sys.exit("usage: baselines_table.py WORK_DIR")
    work = sys.argv[1]
    runs = {(s, p, m): load(work, s, p, m) for s in SPLITS for p in PLANNERS for m in MODES}
    out = []
    out.append("# Baselines: CLS on the benchmark splits\n")
    out.append("nuPlan's closed-loop score (0-100) of the rule-based planners on our splits, non-reactive (NR,\n"
               "logged agents) and reactive (R, IDM agents); rules and simplifications in docs/simulation.md.\n"
               "Made by\n\n```\nexperiments/results/make_baselines.sh build runs/baselines 2\n```\n\n"
               "which runs, for each split, `tddm split --name SPLIT --out runs/baselines/splits/SPLIT` and, for\n"
               "each planner and mode, `tddm simulate --planner P --scenarios runs/baselines/splits/SPLIT/scenarios.h5\n"
               "--mode M --out runs/baselines/SPLIT/P-M --jobs 2`, then `experiments/results/baselines_table.py`.\n")
    versions = sorted({str(r.get("world_version", "unversioned")) for r in runs.values()})
    out.append(f"World version of the splits: {', '.join(versions)} ('unversioned': runs made before scenario files "
               "recorded it).\n")
    out.append("## Final scores\n")
    out.append("| planner | " + " | ".join(f"{s} {m.upper()}" for s in SPLITS for m in MODES) + " |")
    out.append("| --- | " + " | ".join("---" for _ in SPLITS for _ in MODES) + " |")
    for p in PLANNERS:
        out.append(f"| {p} | " + " | ".join(f"{runs[(s, p, m)]['score']:.2f}" for s in SPLITS for m in MODES) + " |")
    out.append("")
    hard = os.path.join(work, "splits", "test14-hard", "split.json")
    if os.path.exists(hard):
        with open(hard) as f:
            h = json.load(f)
        out.append(f"test14-hard: PDM-Closed NR scores {h['pdm_closed_nr_pool_mean']:.2f} on its pool of "
                   f"{len(h['pool'])} generated scenarios and {h['pdm_closed_nr_kept_mean']:.2f} on the "
                   f"{len(h['scenarios'])} it keeps.\n")
    # Issue 7's conditions, checked on the numbers above.
    score = lambda s, p, m: runs[(s, p, m)]["score"]
    out.append("Checks: " + "; ".join(
        f"{s} {m.upper()} PDM-Closed > IDM > constant velocity: "
        f"{'yes' if score(s, 'pdm-closed', m) > score(s, 'idm', m) > score(s, 'constant-velocity', m) else 'NO'}"
        for s in SPLITS for m in MODES) +
        "; test14-hard harder than val14 for PDM-Closed: " + " and ".join(
        f"{m.upper()} {'yes' if score('test14-hard', 'pdm-closed', m) < score('val14', 'pdm-closed', m) else 'NO'}"
        for m in MODES) + ".\n")
    out.append("## Wall-clock time of each run (s, 2 threads)\n")
    if NOTE:
        out.append(NOTE + "\n")
    out.append("| planner | " + " | ".join(f"{s} {m.upper()}" for s in SPLITS for m in MODES) + " |")
    out.append("| --- | " + " | ".join("---" for _ in SPLITS for _ in MODES) + " |")
    for p in PLANNERS:
        out.append(f"| {p} | " + " | ".join(f"{runs[(s, p, m)]['wall_seconds']:.1f}" for s in SPLITS for m in MODES) + " |")
    out.append("")
    for s in SPLITS:
        out.append(f"## {s}: metric means\n")
        out.append("| planner | mode | score | " + " | ".join(SHORT) + " |")
        out.append("| --- | --- | --- | " + " | ".join("---" for _ in SHORT) + " |")
        for p in PLANNERS:
            for m in MODES:
                r = runs[(s, p, m)]
                out.append(f"| {p} | {m.upper()} | {r['score']:.2f} | " +
                           " | ".join(f"{r['metrics'][k]:.3f}" for k in METRICS) + " |")
        out.append("")
        out.append(f"## {s}: score per scenario type\n")
        cols = [(p, m) for p in PLANNERS for m in MODES]
        out.append("| type | n | " + " | ".join(f"{p} {m.upper()}" for p, m in cols) + " |")
        out.append("| --- | --- | " + " | ".join("---" for _ in cols) + " |")
        present = runs[(s, PLANNERS[0], "nr")]["types"]
        types = [t for t in TYPES if t in present] + sorted(t for t in present if t not in TYPES)
        for t in types:
            n = runs[(s, PLANNERS[0], "nr")]["types"][t]["count"]
            out.append(f"| {t} | {n} | " + " | ".join(f"{runs[(s, p, m)]['types'][t]['score']:.1f}" for p, m in cols) + " |")
        out.append("")
    print("\n".join(out))


if __name__ == "__main__":
    main()
