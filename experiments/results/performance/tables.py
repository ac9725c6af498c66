#!/usr/bin/env python3
"""The markdown tables of docs/performance.md from one run of run.sh (its OUT folder):

    python3 experiments/results/performance/tables.py OUT

Every figure is read from the files the benchmarks printed; nothing is typed by hand.
"""
import re
import sys

OPS = re.compile(r"^(tddm|torch \S+)\s+(linear|attention)\s+(.+?)\s+(fwd|bwd)\s+(\d+)\s+([\d.]+)\s+([\d.]+)\s+([\d.]+)"
                 r"\s+([\d.]+)\s+([\d.]+)$")
ROW = re.compile(r"^(tddm \(ours\)(?:, one core busy)?|torch \S+)\s+(\d+)\s+([\d.]+)\s+([\d.]+)\s+([\d.]+)(?:\s+([\d.]+))?$")


def lines(path):
    try:
        with open(path) as f:
            return [l.rstrip("\n") for l in f]
    except OSError:
        return []


def ops_rows(path):
    """{(impl, op, shape, pass, threads): (ms, ratio, peak)}"""
    out = {}
    for l in lines(path):
        m = OPS.match(l)
        if m:
            impl = "tddm" if m[1] == "tddm" else "torch"
            out[(impl, m[2], m[3], m[4], int(m[5]))] = (float(m[6]), float(m[9]), float(m[10]))
    return out


def model_rows(path):
    """{(impl, threads): (step_ms, samples_per_s, latency_ms, peak)}"""
    out = {}
    for l in lines(path):
        m = ROW.match(l)
        if m and m[6] is not None:
            impl = "busy" if "busy" in m[1] else "tddm" if m[1].startswith("tddm") else "torch"
            out[(impl, int(m[2]))] = (float(m[3]), float(m[4]), float(m[5]), float(m[6]))
    return out


def plan_rows(path):
    """{(impl, threads): (median, p99)}"""
    out = {}
    for l in lines(path):
        m = ROW.match(l)
        if m:
            impl = "busy" if "busy" in m[1] else "tddm" if m[1].startswith("tddm") else "torch"
            out[(impl, int(m[2]))] = (float(m[3]), float(m[4]))
    return out


def peak_table(out):
    print("| threads | measured GFLOP/s | assumed GFLOP/s |\n|---|---|---|")
    for l in lines(f"{out}/peak.txt"):
        m = re.match(r"^\s+(\d+)\s+([\d.]+)\s+([\d.]+)\s+([\d.]+)$", l)
        if m:
            print(f"| {m[1]} | {m[2]} | {m[3]} |")
    print()
    rows = {}
    for l in lines(f"{out}/peak.txt"):
        m = re.match(r"^(eigen|ag::gemm)\s+(\S+ (?:nt|tn))\s+(\d+)\s+([\d.]+)\s+([\d.]+)$", l)
        if m:
            rows[(m[1], m[2], int(m[3]))] = (float(m[4]), float(m[5]))
    shapes = list(dict.fromkeys(k[1] for k in rows))
    print("| shape | Eigen, 1 thread | ag::gemm, 1 thread | Eigen, 2 threads | ag::gemm, 2 threads |\n|---|---|---|---|---|")
    for s in shapes:
        cells = [rows.get((b, s, t)) for t in (1, 2) for b in ("eigen", "ag::gemm")]
        print(f"| {s} | " + " | ".join(f"{c[0]:.1f} ({c[1]:.2f})" if c else "-" for c in cells) + " |")
    print()


def ops_table(out):
    old, new = ops_rows(f"{out}/ops_old.txt"), ops_rows(f"{out}/ops_new.txt")
    print("| op | shape | pass | threads | before ms | ratio | after ms | ratio | peak | PyTorch ms | ratio | peak |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for key in [k for k in new if k[0] == "tddm"]:
        _, op, shape, pas, t = key
        o, n, p = old.get(("tddm", op, shape, pas, t)), new[key], new.get(("torch", op, shape, pas, t))
        cell = lambda r, n: " | ".join(["-"] * n) if r is None else " | ".join(f"{v:.2f}" for v in r[:n])
        print(f"| {op} | {shape} | {pas} | {t} | {cell(o, 2)} | {cell(n, 3)} | {cell(p, 3)} |")
    print()


def step_table(out):
    print("| model | batch | threads | before ms | after ms | PyTorch ms | PyTorch / after | step / peak, after |")
    print("|---|---|---|---|---|---|---|---|")
    for name, model, batch in (("small_b32", "small (0.82 M)", 32), ("small_b64", "small", 64), ("paper_b32", "paper (4.63 M)", 32)):
        old, new = model_rows(f"{out}/{name}_old.txt"), model_rows(f"{out}/{name}_new.txt")
        for t in (1, 2):
            o, n, p = old.get(("tddm", t)), new.get(("tddm", t)), new.get(("torch", t))
            if n is None:
                continue
            torch_ms, ratio = (p[0], f"{p[0] / n[0]:.2f}") if p else ("-", "-")
            print(f"| {model} | {batch} | {t} | {o[0] if o else '-'} | {n[0]} | {torch_ms} | {ratio} | {n[3]:.2f} |")
    print()
    print("| model | batch | 1 thread ms, one core busy | 2 threads ms, one core busy | 2 threads / 1 thread |\n|---|---|---|---|---|")
    for name, model, batch in (("small_b32", "small", 32), ("small_b64", "small", 64), ("paper_b32", "paper", 32)):
        new = model_rows(f"{out}/{name}_new.txt")
        one, two = new.get(("busy", 1)), new.get(("busy", 2))
        if one and two:
            print(f"| {model} | {batch} | {one[0]} | {two[0]} | {two[0] / one[0]:.2f} |")
    print()


def plan_table(out):
    old, new = plan_rows(f"{out}/plan_old.txt"), plan_rows(f"{out}/plan_new.txt")
    print("| | 1 thread median / p99 ms | 2 threads median / p99 ms |\n|---|---|---|")
    for label, rows, impl in (("before, idle", old, "tddm"), ("after, idle", new, "tddm"),
                              ("after, one core busy", new, "busy"), ("PyTorch, idle", new, "torch")):
        cells = [rows.get((impl, t)) for t in (1, 2)]
        if any(cells):
            print(f"| {label} | " + " | ".join(f"{c[0]:.2f} / {c[1]:.2f}" if c else "-" for c in cells) + " |")
    print()


def main():
    out = sys.argv[1]
    for l in lines(f"{out}/cpu.txt"):
        print(l)
    print()
    peak_table(out)
    ops_table(out)
    step_table(out)
    plan_table(out)


if __name__ == "__main__":
    main()
