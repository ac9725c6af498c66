#!/usr/bin/env python3
"""The scaling study's table and plot from the kept-checkpoint evaluations of
experiments/scaling/eval_checkpoint.sh.

usage: scaling_table.py OUT_DIR NAME=RUN_DIR[+SAMPLES] [NAME=RUN_DIR[+SAMPLES] ...]
(+SAMPLES: samples the run's starting weights had already seen, for a fine-tuning run started with --init)
Reads RUN_DIR/eval-STEP/{dev-nr/summary.json, open_loop/open_loop.json, probe.md} and
RUN_DIR/metrics.jsonl (samples and wall time at each step); writes OUT_DIR/scaling.svg and prints
markdown rows: run, step, samples, wall minutes, dev NR score [95 % interval], turning types' mean
score, open-loop ADE/FDE at 8 s, off-lane rate, conditional anchor accuracy, lateral-shift probe.
"""
import glob
import json
import os
import re
import sys

TURNS = ["starting_left_turn", "starting_right_turn", "high_lateral_acceleration"]


def load(path):
    try:
        with open(path) as f:
            return json.load(f)
    except FileNotFoundError:
        return None


def wall_at(metrics, step):
    """Samples and training minutes at a step, from the last metrics.jsonl line at or before it
    (samples / samples_per_s is the session's training time; a resumed run restarts that average, so
    it is an estimate)."""
    before = [m for m in metrics if m["step"] <= step]
    if not before:
        return None, None
    line = before[-1]
    per_step = line["samples"] / line["step"]
    return int(round(per_step * step)), per_step * step / max(1e-9, line["samples_per_s"]) / 60.0


def probe_followed(path):
    if not os.path.exists(path):
        return None
    for line in open(path):
        if line.startswith("| all |"):
            return float(line.strip().strip("|").split("|")[-1])
    return None


def rows_of(name, run, offset=0, minutes_offset=0.0):
    metrics = []
    if os.path.exists(os.path.join(run, "metrics.jsonl")):
        metrics = [json.loads(x) for x in open(os.path.join(run, "metrics.jsonl")) if x.strip()]
    out = []
    for d in sorted(glob.glob(os.path.join(run, "eval-*")), key=lambda p: int(re.sub(r"\D", "", p.split("eval-")[-1]) or 0)):
        step_text = d.split("eval-")[-1]
        if not step_text.isdigit():
            continue
        step = int(step_text)
        s = load(os.path.join(d, "dev-nr", "summary.json"))
        if s is None:
            continue
        ol = load(os.path.join(d, "open_loop", "open_loop.json")) or {}
        t = ol.get("tddm", {}).get("all", {})
        samples, minutes = wall_at(metrics, step)
        if samples is not None:
            samples, minutes = samples + offset, minutes + minutes_offset
        turn = sum(s["types"][k]["score"] for k in TURNS if k in s["types"]) / len(TURNS)
        out.append({"name": name, "step": step, "samples": samples, "minutes": minutes, "score": s["score"],
                    "ci": s["score_ci95"], "turn": turn, "ade8": t.get("ade_8s"), "fde8": t.get("fde_8s"),
                    "off_lane": t.get("off_lane_rate"), "acc": (t.get("anchor_accuracy") or [None, None])[1],
                    "probe": probe_followed(os.path.join(d, "probe.md"))})
    return out


def fmt(v, digits=2):
    return "-" if v is None else f"{v:.{digits}f}"


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    out_dir = sys.argv[1]
    rows = []
    for arg in sys.argv[2:]:
        name, run = arg.split("=", 1)
        offset, minutes_offset = 0, 0.0
        if "+" in run:
            run, base = run.split("+", 1)
            offset = int(base)
            # the starting weights' training minutes, at the first run's rate
            first = [r for r in rows if r["samples"] and r["name"] == rows[0]["name"]]
            if first:
                rate = first[-1]["samples"] / max(1e-9, first[-1]["minutes"])
                minutes_offset = offset / rate
        rows += rows_of(name, run, offset, minutes_offset)
    print("| run | step | samples seen | train min | dev NR [95 % interval] | turning types (mean) | ADE 8 s | FDE 8 s | off-lane | cond. anchor acc | 2 m shift followed |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for r in rows:
        print(f"| {r['name']} | {r['step']} | {r['samples'] or '-'} | {fmt(r['minutes'], 0)} | {r['score']:.2f} "
              f"[{r['ci'][0]:.1f}, {r['ci'][1]:.1f}] | {r['turn']:.1f} | {fmt(r['ade8'])} | {fmt(r['fde8'])} | "
              f"{fmt(r['off_lane'], 3)} | {fmt(r['acc'], 3)} | {fmt(r['probe'])} |")
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.8))
    for name in dict.fromkeys(r["name"] for r in rows):
        rs = [r for r in rows if r["name"] == name and r["samples"]]
        x = [r["samples"] / 1000 for r in rs]
        ax[0].errorbar(x, [r["score"] for r in rs], yerr=[[r["score"] - r["ci"][0] for r in rs], [r["ci"][1] - r["score"] for r in rs]],
                       fmt="o-", capsize=3, label=name)
        ax[1].plot(x, [r["ade8"] for r in rs], "o-", label=name)
    ax[0].set_xlabel("samples seen (thousands)"), ax[0].set_ylabel("dev closed-loop score (NR)"), ax[0].legend()
    ax[1].set_xlabel("samples seen (thousands)"), ax[1].set_ylabel("open-loop ADE at 8 s (m)"), ax[1].legend()
    fig.tight_layout()
    os.makedirs(out_dir, exist_ok=True)
    fig.savefig(os.path.join(out_dir, "scaling.svg"))


if __name__ == "__main__":
    main()
