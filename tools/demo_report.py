#!/usr/bin/env python3
"""The demo's report: the closed-loop score table (printed and in index.html), the loss curve and score
bars as PNG, the open-loop table, renders of plans and of the worst closed-loop runs.
    .venv/bin/python tools/demo_report.py out/demo
"""
import glob
import html
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

# "tddm" is the model the demo trains; "tddm-world" the shipped, longer-trained models/tddm-world.
PLANNERS = ["log-replay", "constant-velocity", "idm", "pdm-closed", "tddm", "tddm-world"]


def scores(d):
    table = {}
    for p in PLANNERS:
        for mode in ("nr", "r"):
            f = os.path.join(d, "sim", "%s_%s" % (p, mode), "summary.json")
            if os.path.exists(f):
                with open(f) as fh:
                    table.setdefault(p, {})[mode] = json.load(fh)
    return table


def score_markdown(table):
    lines = ["| planner | NR score | R score | NR no at-fault collision | NR drivable | NR progress |",
             "|---|---|---|---|---|---|"]
    for p in PLANNERS:
        if p not in table:
            continue
        nr, r = table[p].get("nr", {}), table[p].get("r", {})
        m = nr.get("metrics", {})

        def get(key):
            v = m.get(key)
            return "%.3f" % v if isinstance(v, (int, float)) else "-"

        lines.append("| %s | %.2f | %.2f | %s | %s | %s |" % (p, nr.get("score", float("nan")), r.get("score", float("nan")),
                                                           get("no_ego_at_fault_collisions"), get("drivable_area_compliance"),
                                                           get("ego_progress_along_expert_route")))
    return "\n".join(lines)


def plot_loss(d, out):
    f = os.path.join(d, "run", "metrics.jsonl")
    if not os.path.exists(f):
        return
    rows = [json.loads(x) for x in open(f) if x.strip()]
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.6))
    ax[0].plot([r["step"] for r in rows], [r["train_loss"] for r in rows], label="train")
    val = [r for r in rows if "val_loss" in r]
    ax[0].plot([r["step"] for r in val], [r["val_loss"] for r in val], "o-", label="validation")
    ax[0].set_yscale("log"), ax[0].set_xlabel("step"), ax[0].set_title("loss"), ax[0].legend()
    ax[1].plot([r["step"] for r in val], [r["val_top_ade"] for r in val], "o-", label="ADE, top-scored anchor")
    ax[1].plot([r["step"] for r in val], [r["val_min_ade"] for r in val], "o-", label="minADE, all anchors")
    ax[1].set_xlabel("step"), ax[1].set_ylabel("m"), ax[1].set_title("validation (one call at t_max)"), ax[1].legend()
    fig.tight_layout()
    fig.savefig(out, dpi=110)


def plot_scores(table, out):
    names = [p for p in PLANNERS if p in table]
    nr = [table[p].get("nr", {}).get("score", 0) for p in names]
    r = [table[p].get("r", {}).get("score", 0) for p in names]
    fig, ax = plt.subplots(figsize=(7, 3.6))
    x = range(len(names))
    ax.bar([i - 0.2 for i in x], nr, 0.4, label="non-reactive")
    ax.bar([i + 0.2 for i in x], r, 0.4, label="reactive")
    ax.set_xticks(list(x)), ax.set_xticklabels(names), ax.set_ylabel("closed-loop score (0-100)"), ax.legend()
    fig.tight_layout()
    fig.savefig(out, dpi=110)


def main():
    d = sys.argv[1]
    table = scores(d)
    md = score_markdown(table)
    print("closed-loop scores on %s/split (nuPlan CLS rules, 0-100):" % d)
    print(md)
    plot_loss(d, os.path.join(d, "loss_curve.png"))
    plot_scores(table, os.path.join(d, "scores.png"))
    open_loop = ""
    f = os.path.join(d, "open_loop", "open_loop.md")
    if os.path.exists(f):
        open_loop = open(f).read()
    plans = sorted(glob.glob(os.path.join(d, "plan_*.svg")))
    worst = sorted(glob.glob(os.path.join(d, "sim", "tddm_nr", "renders", "*.svg")))[:3]
    rel = lambda p: os.path.relpath(p, d)
    page = ["<html><head><meta charset='utf-8'><title>tddm demo</title></head><body style='font-family:sans-serif'>",
            "<h1>tddm demo</h1>", "<h2>Closed-loop scores (70 scenarios, 5 per type)</h2>",
            "<pre>%s</pre>" % html.escape(md), "<img src='scores.png'>", "<h2>Training</h2>", "<img src='loss_curve.png'>",
            "<h2>Open loop (validation world)</h2>", "<pre>%s</pre>" % html.escape(open_loop), "<h2>Plans</h2>"]
    page += ["<img src='%s' width='420'>" % rel(p) for p in plans]
    page += ["<h2>TDDM's worst closed-loop runs (non-reactive)</h2>"]
    page += ["<img src='%s' width='520'>" % rel(p) for p in worst]
    page += ["</body></html>"]
    with open(os.path.join(d, "index.html"), "w") as fh:
        fh.write("\n".join(page))
    print("report: %s" % os.path.join(d, "index.html"))


if __name__ == "__main__":
    main()
