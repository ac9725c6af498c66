#!/usr/bin/env python3
"""experiments/results/realdata.md from make_realdata.sh's outputs (and realdata_notes.md, the findings).

    realdata_table.py WORK CHOSEN HELD MODEL_DIR [MODEL_DIR ...]

WORK: the conversion folder (scenes.h5, compare_*.md, open_loop/<model>/, sim/<planner>-<mode>/);
CHOSEN, HELD: comma-separated scenario ids. The first model is the one simulated in closed loop.
"""
import json
import os
import sys

PLANNERS = ["log-replay", "constant-velocity", "idm", "pdm-closed", "tddm"]


def read(path):
    with open(path) as f:
        return f.read()


def pooled(rows, ids, key):
    """Sample-weighted mean of a per-scene figure over the scenes in ids."""
    n = sum(rows[i]["samples"] for i in ids if i in rows)
    return sum(rows[i][key] * rows[i]["samples"] for i in ids if i in rows) / n if n else float("nan")


def open_loop_section(work, models, chosen, held):
    out = ["## Open loop per recorded scene", "",
           "`tddm evaluate --by scenario` on every sample (2 s history, 8 s future). Targets (issue 14): TDDM's "
           "ADE at 8 s below constant velocity's, at 2 s within 1.5x of it; collision and off-lane rates below "
           "constant velocity's.", ""]
    head = "| model | planner | scenes | samples | ADE 2s | ADE 8s | collision | off-lane |"
    out += [head, "|" + "---|" * 8]
    for model in models:
        name = model.rstrip("/").replace("/", "_")
        j = json.load(open(os.path.join(work, "open_loop", name, "open_loop.json")))
        scenes = sorted(k for k in j["tddm"] if k != "all")
        groups = [(s, [s]) for s in scenes] + [("chosen 4", chosen), ("held-out 3", held), ("all 7", scenes)]
        for planner in ("tddm", "constant-velocity"):
            if planner == "constant-velocity" and model != models[0]:
                continue  # the same figures for every model
            rows = j[planner]
            for label, ids in groups:
                n = sum(rows[i]["samples"] for i in ids if i in rows)
                vals = [pooled(rows, ids, k) for k in ("ade_2s", "ade_8s", "collision_rate", "off_lane_rate")]
                out.append(f"| {'`' + model + '`' if planner == 'tddm' else '-'} | {planner} | {label} | {n} | "
                           + " | ".join(f"{v:.3f}" for v in vals) + " |")
    return out


def closed_loop_section(work, model):
    out = ["## Closed loop per recorded scene (CLS 0-100)", "",
           f"`tddm simulate` on the 7 converted scenes (15 s from frame 20), TDDM = `{model}`. NR: the agents "
           "replay their logs; R: IDM agents start from their logged states.", ""]
    for mode in ("nr", "r"):
        table = {}
        for p in PLANNERS:
            path = os.path.join(work, "sim", f"{p}-{mode}", "results.jsonl")
            table[p] = {json.loads(l)["id"]: json.loads(l) for l in open(path)}
        ids = sorted(table["log-replay"])
        out += [f"### {mode.upper()}", "", "| scene | " + " | ".join(PLANNERS) + " |", "|" + "---|" * (len(PLANNERS) + 1)]
        for i in ids:
            out.append(f"| {i} | " + " | ".join(f"{100 * table[p][i]['score']:.1f}" for p in PLANNERS) + " |")
        out.append("| mean | " + " | ".join(f"{100 * sum(r['score'] for r in table[p].values()) / len(ids):.1f}"
                                            for p in PLANNERS) + " |")
        wins = sum(table["tddm"][i]["score"] >= table["idm"][i]["score"] for i in ids)
        out += ["", f"TDDM at or above IDM on {wins} of {len(ids)} scenes ({mode.upper()}; target NR: 5 of 7).", ""]
        # Which metric zeroed or cut each TDDM scene: the reader's first question.
        out += ["| scene | TDDM's failing metrics |", "|---|---|"]
        for i in ids:
            m = table["tddm"][i]["metrics"]
            bad = [f"{k} {v:.2f}" for k, v in m.items() if v < 1]
            out.append(f"| {i} | {', '.join(bad) or '-'} |")
        out.append("")
    return out


def main():
    if len(sys.argv) < 5:
        sys.exit(__doc__)
    work, chosen, held, models = sys.argv[1], sys.argv[2].split(","), sys.argv[3].split(","), sys.argv[4:]
    md = ["# Recorded scenes against the generated world (issue 14)", "",
          "Made by `experiments/results/make_realdata.sh experiments/results/realdata.md " + " ".join(models) + "`.",
          "The 7 recorded scenes of `../shared/realdata` (6 nuScenes, 1 Waymo; never training data) converted by "
          "`tools/convert_scenarionet.py`; generated = the world recipe's validation scenes "
          "(`cache/world/world-201-140/scenes.h5`, the first 3000 evenly spaced samples).", ""]
    notes = os.path.join(os.path.dirname(os.path.abspath(__file__)), "realdata_notes.md")
    if os.path.exists(notes):  # the hand-written findings: kept apart so that regenerating keeps them
        md += read(notes).rstrip().splitlines() + [""]
    md += ["## The scene tensors, feature by feature", "",
           "Median [5 %, 95 %] per feature; histograms side by side: "
           "[lanes](realdata/lanes.svg), [limits and lights](realdata/limits_lights.svg), [route](realdata/route.svg), "
           "[agents](realdata/agents.svg), [ego](realdata/ego.svg) (all 7 scenes; `chosen_*.svg` and `held_*.svg` "
           "for the 4 scenes the changes were chosen from and the 3 held out).", ""]
    md += read(os.path.join(work, "compare_all.md")).splitlines() + [""]
    for label, f in (("the 4 chosen scenes", "compare_chosen.md"), ("the 3 held-out scenes", "compare_held.md")):
        md += [f"<details><summary>{label}</summary>", ""] + read(os.path.join(work, f)).splitlines() + ["", "</details>", ""]
    md += open_loop_section(work, models, chosen, held) + [""]
    md += closed_loop_section(work, models[0])
    print("\n".join(md))


if __name__ == "__main__":
    main()
