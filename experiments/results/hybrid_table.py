#!/usr/bin/env python3
"""Tables of make_hybrid_eval.sh: tddm-hybrid variants next to plain TDDM, PDM-Closed and IDM on each
split and mode (95 % bootstrap intervals), the share of planner calls that returned a model proposal,
and per scenario type the variants against PDM-Closed.

usage: hybrid_table.py WORK_DIR BASELINE_DIR PLAIN_TDDM_DIR SPLITS VARIANTS
Reads WORK/<split>/<variant>-{nr,r}/summary.json, BASELINE/<split>/<planner>-{nr,r}/summary.json and
PLAIN/<split>/tddm-{nr,r}/summary.json; prints markdown to stdout.
"""
import os
import sys

from eval_table import load_json, with_ci


def cell(s):
    return "-" if s is None else with_ci(s)


def model_share(s):
    c = (s or {}).get("planner_counters")
    if not c or not c.get("calls"):
        return "-"
    return f"{c.get('model_chosen', 0) / c['calls']:.2f}"


def main():
    work, base, plain, splits, variants = sys.argv[1:6]
    names = [v.split("=", 1)[0] for v in variants.split()]
    overrides = {v.split("=", 1)[0]: v.split("=", 1)[1] for v in variants.split()}
    splits = splits.split(",")
    rows = [("tddm", lambda sp, m: load_json(os.path.join(plain, sp, f"tddm-{m}", "summary.json")))]
    for n in names:
        rows.append((f"tddm-hybrid: {n}", lambda sp, m, n=n: load_json(os.path.join(work, sp, f"{n}-{m}", "summary.json"))))
    for p in ("pdm-closed", "idm"):
        rows.append((p, lambda sp, m, p=p: load_json(os.path.join(base, sp, f"{p}-{m}", "summary.json"))))

    print("# tddm-hybrid: the learnt proposals scored by PDM-Closed's scorer\n")
    print("Made by `experiments/results/make_hybrid_eval.sh` (model folder, splits, this file; VARIANTS as")
    print("listed below), from deterministic runs: closed-loop score (CLS, 0-100) with 95 % percentile-")
    print("bootstrap intervals over scenarios. The settings were chosen on the dev split")
    print("(docs/simulation.md, section tddm-hybrid); these splits were evaluated once with them. A")
    print("variant without R figures was run NR only.\n")
    print("Variants (`tddm simulate --planner tddm-hybrid --model MODEL KEY=VALUE ...`):\n")
    for n in names:
        o = overrides[n]
        print(f"- **{n}**: " + ("defaults" if o == "-" else " ".join(f"`{x}`" for x in o.split(";"))))
    print()
    header = "| planner | " + " | ".join(f"{sp} NR | {sp} R" for sp in splits) + " |"
    print(header)
    print("|" + " --- |" * (1 + 2 * len(splits)))
    for label, get in rows:
        cells = [cell(get(sp, m)) for sp in splits for m in ("nr", "r")]
        print(f"| {label} | " + " | ".join(cells) + " |")
    print("\nShare of planner calls that returned a model proposal (the rest: PDM's centre-line proposals,")
    print("emergency brakes, stops):\n")
    print("| variant | " + " | ".join(f"{sp} NR | {sp} R" for sp in splits) + " |")
    print("|" + " --- |" * (1 + 2 * len(splits)))
    for n in names:
        cells = [model_share(load_json(os.path.join(work, sp, f"{n}-{m}", "summary.json"))) for sp in splits for m in ("nr", "r")]
        print(f"| {n} | " + " | ".join(cells) + " |")

    for sp in splits:
        pdm = load_json(os.path.join(base, sp, "pdm-closed-nr", "summary.json"))
        tddm = load_json(os.path.join(plain, sp, "tddm-nr", "summary.json"))
        if not pdm:
            continue
        print(f"\n## {sp}, NR, per scenario type\n")
        print("| type | n | tddm | " + " | ".join(names) + " | pdm-closed |")
        print("|" + " --- |" * (4 + len(names)))
        runs = [load_json(os.path.join(work, sp, f"{n}-nr", "summary.json")) for n in names]
        for t, v in sorted(pdm["types"].items()):
            ref = v["score"]
            cells = []
            for r in runs:
                if not r or t not in r["types"]:
                    cells.append("-")
                    continue
                s = r["types"][t]["score"]
                mark = " (+)" if s > ref + 2 else (" (-)" if s < ref - 2 else "")
                cells.append(f"{s:.1f}{mark}")
            tt = f"{tddm['types'][t]['score']:.1f}" if tddm and t in tddm["types"] else "-"
            print(f"| {t} | {v['count']} | {tt} | " + " | ".join(cells) + f" | {ref:.1f} |")
        print("\n(+) / (-): more than 2 points above / below PDM-Closed on that type.")


if __name__ == "__main__":
    main()
