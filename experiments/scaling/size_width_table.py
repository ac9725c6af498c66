#!/usr/bin/env python3
"""Issue 13's scaling study (b) training scenarios and (c) model width: tables and one plot.

usage: size_width_table.py OUT_SVG LABEL:SCENARIOS:RUN_DIR:STEP [...]
Each argument is one evaluated checkpoint (RUN_DIR/eval-STEP from eval_checkpoint.sh, with dev2-nr
beside dev-nr): LABEL names the study row ("1.4 k", "medium"), SCENARIOS the training scenarios.
Prints one markdown table (dev, dev2 and dev + dev2 NR with 95 % bootstrap intervals over the pooled
scenarios, open loop, probe, samples and training minutes) and writes the plot: score against
training scenarios, and against training minutes.
"""
import json
import os
import random
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from scaling_table import fmt, load, probe_followed, wall_at  # noqa: E402


def scenario_scores(path):
    return [json.loads(line)["score"] for line in open(path) if line.strip()]


def bootstrap(scores, resamples=2000, seed=0):
    rng = random.Random(seed)
    n = len(scores)
    means = sorted(sum(scores[rng.randrange(n)] for _ in range(n)) / n for _ in range(resamples))
    return 100 * means[int(0.025 * resamples)], 100 * means[int(0.975 * resamples) - 1]


def row(label, scenarios, run, step):
    d = os.path.join(run, f"eval-{step}")
    dev, dev2 = (load(os.path.join(d, f"{s}-nr", "summary.json")) for s in ("dev", "dev2"))
    pooled = scenario_scores(os.path.join(d, "dev-nr", "results.jsonl")) + scenario_scores(os.path.join(d, "dev2-nr", "results.jsonl"))
    metrics = [json.loads(x) for x in open(os.path.join(run, "metrics.jsonl")) if x.strip()]
    samples, minutes = wall_at(metrics, int(step))
    ol = (load(os.path.join(d, "open_loop", "open_loop.json")) or {}).get("tddm", {}).get("all", {})
    right = [s["types"].get("starting_right_turn", {}).get("score") for s in (dev, dev2)]
    return {"label": label, "scenarios": int(scenarios), "step": int(step), "samples": samples, "minutes": minutes,
            "dev": dev["score"], "dev2": dev2["score"], "pooled": 100 * sum(pooled) / len(pooled),
            "ci": bootstrap(pooled), "right": right, "ade8": ol.get("ade_8s"), "off_lane": ol.get("off_lane_rate"),
            "probe": probe_followed(os.path.join(d, "probe.md"))}


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    rows = [row(*arg.split(":")) for arg in sys.argv[2:]]
    print("| run | training scenarios | step | samples seen | train min | dev NR | dev2 NR | dev + dev2 NR [95 % interval] "
          "| right turn (dev / dev2) | ADE 8 s | off-lane | 2 m shift followed |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for r in rows:
        print(f"| {r['label']} | {r['scenarios']} | {r['step']} | {r['samples']} | {fmt(r['minutes'], 0)} | {r['dev']:.2f} | "
              f"{r['dev2']:.2f} | {r['pooled']:.2f} [{r['ci'][0]:.1f}, {r['ci'][1]:.1f}] | "
              f"{fmt(r['right'][0], 1)} / {fmt(r['right'][1], 1)} | {fmt(r['ade8'])} | {fmt(r['off_lane'], 3)} | {fmt(r['probe'])} |")
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.8))
    for label in dict.fromkeys(r["label"].split(" @")[0] for r in rows):
        rs = [r for r in rows if r["label"].split(" @")[0] == label]
        err = [[r["pooled"] - r["ci"][0] for r in rs], [r["ci"][1] - r["pooled"] for r in rs]]
        ax[0].errorbar([r["scenarios"] for r in rs], [r["pooled"] for r in rs], yerr=err, fmt="o", capsize=3, label=label)
        ax[1].errorbar([r["minutes"] for r in rs], [r["pooled"] for r in rs], yerr=err, fmt="o-", capsize=3, label=label)
    ax[0].set_xscale("log")
    ax[0].set_xlabel("training scenarios"), ax[0].set_ylabel("dev + dev2 closed-loop score (NR)"), ax[0].legend(fontsize=7)
    ax[1].set_xlabel("training minutes (this run's clock)"), ax[1].set_ylabel("dev + dev2 closed-loop score (NR)")
    ax[1].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(sys.argv[1])


if __name__ == "__main__":
    main()
