#!/usr/bin/env python3
"""Tables of make_tddm_eval.sh: closed-loop scores with 95 % bootstrap intervals on each split and
mode next to the baselines, per scenario type, and open loop on synthetic and recorded scenes.

usage: eval_table.py WORK_DIR BASELINE_DIR MODEL_DIR SPLITS
Reads WORK/<split>/tddm-{nr,r}/summary.json, BASELINE/<split>/<planner>-{nr,r}/summary.json and
WORK/open_loop_{val,real}/open_loop.json; prints markdown to stdout.
"""
import json
import os
import sys

BASELINES = ["constant-velocity", "idm", "pdm-closed"]
METRICS = ["no_ego_at_fault_collisions", "drivable_area_compliance", "driving_direction_compliance",
           "ego_is_making_progress", "ego_progress_along_expert_route", "time_to_collision_within_bound",
           "speed_limit_compliance", "ego_is_comfortable"]
SHORT = ["collisions", "drivable", "direction", "making progress", "progress", "TTC", "speed limit", "comfort"]
OPEN_COLUMNS = ["ade_2s", "ade_4s", "ade_8s", "fde_2s", "fde_8s", "miss_rate", "collision_rate", "off_lane_rate"]


def load_json(path):
    try:
        with open(path) as f:
            return json.load(f)
    except FileNotFoundError:
        return None


def with_ci(s):
    lo, hi = s.get("score_ci95", [float("nan")] * 2)
    return f"{s['score']:.2f} [{lo:.1f}, {hi:.1f}]"


def runs_of(work, base, split):
    runs = {}
    for m in ("nr", "r"):
        runs[("tddm", m)] = load_json(os.path.join(work, split, f"tddm-{m}", "summary.json"))
        for p in BASELINES:
            runs[(p, m)] = load_json(os.path.join(base, split, f"{p}-{m}", "summary.json"))
    return runs


def world_versions(work, base, splits):
    """The world versions of the scenario files every closed-loop run here read ('unversioned': a run
    made before scenario files recorded it)."""
    seen = set()
    for s in splits:
        for r in runs_of(work, base, s).values():
            if r is not None:
                seen.add(str(r.get("world_version", "unversioned")))
    return ", ".join(sorted(seen)) or "-"


def overview(work, base, splits):
    out = [f"World version of the splits: {world_versions(work, base, splits)}.\n",
           "## Closed-loop score (CLS, 0-100) with 95 % bootstrap intervals over scenarios\n",
           "| planner | " + " | ".join(f"{s} {m}" for s in splits for m in ("NR", "R")) + " |",
           "| --- | " + " | ".join("---" for _ in splits for _ in "ab") + " |"]
    for p in BASELINES + ["tddm"]:
        cells = []
        for s in splits:
            runs = runs_of(work, base, s)
            for m in ("nr", "r"):
                r = runs[(p, m)]
                cells.append("-" if r is None else with_ci(r))
        out.append(f"| {p} | " + " | ".join(cells) + " |")
    out.append("")
    return out


def per_split(work, base, split):
    runs = runs_of(work, base, split)
    tddm_nr = runs[("tddm", "nr")]
    if tddm_nr is None:
        return [f"## {split}\n", "(not run)\n"]
    out = [f"## {split}: metric means\n", "| planner | mode | score | " + " | ".join(SHORT) + " |",
           "| --- | --- | --- | " + " | ".join("---" for _ in SHORT) + " |"]
    for p in BASELINES + ["tddm"]:
        for m in ("nr", "r"):
            s = runs[(p, m)]
            if s is not None:
                out.append(f"| {p} | {m.upper()} | {s['score']:.2f} | " +
                           " | ".join(f"{s['metrics'][k]:.3f}" for k in METRICS) + " |")
    cols = [(p, m) for p in ("idm", "pdm-closed", "tddm") for m in ("nr", "r") if runs[(p, m)] is not None]
    out += [f"\n## {split}: per scenario type (score [95 % interval])\n",
            "| type | n | " + " | ".join(f"{p} {m.upper()}" for p, m in cols) + " |",
            "| --- | --- | " + " | ".join("---" for _ in cols) + " |"]
    for t, tj in tddm_nr["types"].items():
        cells = []
        for c in cols:
            v = runs[c]["types"].get(t)
            cells.append("-" if v is None else f"{v['score']:.1f} [{v['score_ci95'][0]:.0f}, {v['score_ci95'][1]:.0f}]"
                         if "score_ci95" in v else f"{v['score']:.1f}")
        out.append(f"| {t} | {tj['count']} | " + " | ".join(cells) + " |")
    out.append("")
    return out


def open_loop(path, title):
    j = load_json(path)
    if j is None:
        return [f"## {title}\n", "(not run)\n"]
    out = [f"## {title}\n", f"{j['samples']} samples of `{j['scenes']}`.\n",
           "| planner | " + " | ".join(OPEN_COLUMNS) + " | anchor acc (uncond / cond) |",
           "| --- | " + " | ".join("---" for _ in OPEN_COLUMNS) + " | --- |"]
    for p in ("tddm", "constant-velocity", "expert-nearest-anchor"):
        if p not in j:
            continue
        row = j[p]["all"]
        acc = row.get("anchor_accuracy")
        out.append(f"| {p} | " + " | ".join(f"{row[c]:.3f}" for c in OPEN_COLUMNS) + " | " +
                   ("-" if acc is None else f"{acc[0]:.3f} / {acc[1]:.3f}") + " |")
    if "tddm" in j and len(j["tddm"]) > 2:
        out += ["\nPer type (TDDM; the expert-nearest anchor's ADE at 8 s is the anchors' coverage of the type):\n",
                "| type | samples | TDDM ADE 8s | TDDM FDE 8s | off-lane | anchor acc (uncond / cond) | nearest-anchor ADE 8s |",
                "| --- | --- | --- | --- | --- | --- | --- |"]
        for t, row in j["tddm"].items():
            if t == "all":
                continue
            acc = row.get("anchor_accuracy", [float("nan")] * 2)
            near = j.get("expert-nearest-anchor", {}).get(t, {}).get("ade_8s", float("nan"))
            out.append(f"| {t} | {row['samples']} | {row['ade_8s']:.2f} | {row['fde_8s']:.2f} | {row['off_lane_rate']:.3f} | "
                       f"{acc[0]:.3f} / {acc[1]:.3f} | {near:.2f} |")
    out.append("")
    return out


def main():
    if len(sys.argv) != 5:
        sys.exit("usage: eval_table.py WORK_DIR BASELINE_DIR MODEL_DIR SPLITS")
    work, base, model, splits = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4].split(",")
    cfg = load_json(os.path.join(model, "config.json")) or {}
    out = [f"Model folder `{model}` (step {cfg.get('source', {}).get('step', '?')}); inference settings "
           f"`{json.dumps(cfg.get('inference', {}), sort_keys=True)}`.\n"]
    out += overview(work, base, splits)
    for s in splits:
        out += per_split(work, base, s)
    out += open_loop(os.path.join(work, "open_loop_val", "open_loop.json"), "Open loop on synthetic validation scenes")
    out += open_loop(os.path.join(work, "open_loop_real", "open_loop.json"),
                     "Open loop on the recorded scenes (../shared/realdata, converted)")
    print("\n".join(out))


if __name__ == "__main__":
    main()
