#!/usr/bin/env python3
"""PyTorch at `tddm bench ops`' shapes: linear (F.linear with bias) and multi-head attention (the same
QK^T / sqrt(dh), softmax, PV as ours, written out), forward and backward, 1 and 2 threads.
Writes JSON (--out) with one row per (op, shape, pass, threads); `tddm bench ops --torch` merges it in.
    .venv/bin/python tests/reference/bench_ops_ref.py --linear 2240,192,192 --attention 8,107,6,192
"""
import argparse
import sys

import torch
import torch.nn.functional as F

from bench_ref import median_time, torch_blas, write_result


def linear_case(M, K, N):
    x = torch.randn(M, K, requires_grad=True)
    W = torch.randn(N, K, requires_grad=True)
    b = torch.randn(N, requires_grad=True)
    seed = torch.randn(M, N)
    y = F.linear(x, W, b)

    def fwd():
        with torch.no_grad():
            F.linear(x, W, b)

    def bwd():  # backward alone, on one graph kept alive (as ours: gradients accumulate)
        y.backward(seed, retain_graph=True)

    return fwd, bwd


def attention_case(B, T, H, D):
    dh = D // H
    q, k, v = (torch.randn(B, T, D, requires_grad=True) for _ in range(3))

    def attend(q, k, v):
        def heads(t):
            return t.view(B, T, H, dh).transpose(1, 2)
        p = torch.softmax(heads(q) @ heads(k).transpose(-1, -2) / dh ** 0.5, dim=-1)
        return (p @ heads(v)).transpose(1, 2).reshape(B, T, D)

    y = attend(q, k, v)
    seed = torch.randn(B, T, D)

    def fwd():
        with torch.no_grad():
            attend(q, k, v)

    def bwd():
        y.backward(seed, retain_graph=True)

    return fwd, bwd


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--linear", action="append", default=[], help="M,K,N")
    ap.add_argument("--attention", action="append", default=[], help="B,T,H,D")
    ap.add_argument("--threads", default="1,2")
    ap.add_argument("--out")
    args = ap.parse_args()
    rows = []
    for threads in [int(t) for t in args.threads.split(",")]:
        torch.set_num_threads(threads)
        cases = [("linear", s, linear_case(*map(int, s.split(",")))) for s in args.linear]
        cases += [("attention", s, attention_case(*map(int, s.split(",")))) for s in args.attention]
        for op, shape, (fwd, bwd) in cases:
            for name, fn in (("fwd", fwd), ("bwd", bwd)):
                ms = median_time(fn, 7, 0.025) * 1e3
                rows.append({"op": op, "shape": shape, "pass": name, "threads": threads, "ms": ms})
                print("torch %s %s %s %d thread(s): %.4f ms" % (op, shape, name, threads, ms), file=sys.stderr)
    write_result({"torch": torch_blas(), "rows": rows}, args.out)


if __name__ == "__main__":
    main()
