#!/usr/bin/env python3
"""ONNX Runtime's side of `tddm bench plan --onnx`: the planning call of tools/plan_onnx.py (encoder.onnx,
then one denoiser.onnx call per solver step with both CFG paths batched, the sampler in numpy) on
ONNX Runtime's CPU provider through its Python API, configured as a deployment would be: graph
optimization ORT_ENABLE_ALL, intra-op threads = the thread count, one inter-op thread, sequential
execution, warm-up calls first. Times are taken around session.run only (the numpy host loop is
reported apart), per call: the whole planning call, the encoder, the first denoiser call (M anchors
per path) and the later ones (one row per path)."""
import argparse
import json
import os
import sys
import time

import numpy as np
import onnxruntime as ort

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, "tools"))
import plan_onnx  # noqa: E402


class Timed:
    """A session whose run() adds its wall time to a list."""

    def __init__(self, session, log):
        self.session, self.log = session, log

    def run(self, outputs, feeds):
        t = time.perf_counter()
        out = self.session.run(outputs, feeds)
        self.log.append(1e3 * (time.perf_counter() - t))
        return out


def pct(v, q):
    return float(np.percentile(np.asarray(v), q))


def profile(model, scene, eps, calls, warmup):
    """ms per planning call by ONNX op type, from ONNX Runtime's own profiler (1 thread)."""
    planner = plan_onnx.OnnxPlanner(model, 1)
    so = planner.session_options
    so.enable_profiling = True
    so.profile_file_prefix = os.path.join(os.path.dirname(os.path.abspath(model)), "ort_profile")
    planner.encoder = ort.InferenceSession(os.path.join(model, "encoder.onnx"), so, providers=["CPUExecutionProvider"])
    planner.denoiser = ort.InferenceSession(os.path.join(model, "denoiser.onnx"), so, providers=["CPUExecutionProvider"])
    for _ in range(warmup):
        planner.sample(planner.encode(scene), eps, {})
    start = {}
    for name, s in (("encoder", planner.encoder), ("denoiser", planner.denoiser)):
        start[name] = s.get_profiling_start_time_ns()
    for _ in range(calls):
        planner.sample(planner.encode(scene), eps, {})
    by_op = {}
    for s in (planner.encoder, planner.denoiser):
        path = s.end_profiling()
        with open(path) as f:
            events = json.load(f)
        os.remove(path)
        kernels = [e for e in events if e.get("cat") == "Node" and e.get("name", "").endswith("_kernel_time")]
        # The last `calls` planning calls' kernels (the warm-up ones come first).
        per_run = {}
        for e in kernels:
            per_run.setdefault(e["args"].get("op_name", "?"), []).append(e["dur"])
        for op, durs in per_run.items():
            n = len(durs) * calls // (calls + warmup)  # kernels of the timed calls
            by_op[op] = by_op.get(op, 0.0) + sum(durs[-n:]) / 1e3 / calls if n else by_op.get(op, 0.0)
    return by_op


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--model", required=True)
    ap.add_argument("--inputs", required=True, help="HDF5 with scene/<key> [1, ...] and noise [paths, M, 80, 4]")
    ap.add_argument("--calls", type=int, default=50)
    ap.add_argument("--threads", default="1,2")
    ap.add_argument("--warmup", type=int, default=5)
    ap.add_argument("--profile", action="store_true", help="also ONNX Runtime's profiler at 1 thread: ms per call by op type")
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    scene, eps, _, _ = plan_onnx.read_trace(a.inputs)
    rows = []
    for threads in [int(t) for t in a.threads.split(",")]:
        planner = plan_onnx.OnnxPlanner(a.model, threads)
        enc_log, den_log = [], []
        planner.encoder, planner.denoiser = Timed(planner.encoder, enc_log), Timed(planner.denoiser, den_log)
        total, encoder, first, later, host = [], [], [], [], []
        for i in range(a.warmup + a.calls):
            enc_log.clear(), den_log.clear()
            t = time.perf_counter()
            planner.sample(planner.encode(scene), eps, {})
            wall = 1e3 * (time.perf_counter() - t)
            if i < a.warmup:
                continue
            runs = sum(enc_log) + sum(den_log)
            total.append(runs), encoder.append(enc_log[0]), first.append(den_log[0]), host.append(wall - runs)
            later.extend(den_log[1:])
        rows.append({"threads": threads, "median_ms": pct(total, 50), "p99_ms": pct(total, 99),
                     "encoder_ms": pct(encoder, 50), "first_call_ms": pct(first, 50),
                     "later_call_ms": pct(later, 50) if later else 0.0, "host_loop_ms": pct(host, 50)})
    result = {}
    if a.profile:
        result["profile"] = profile(a.model, scene, eps, a.calls, a.warmup)
    so = planner.session_options
    options = {"graph_optimization_level": str(so.graph_optimization_level), "intra_op_num_threads": "per row",
               "inter_op_num_threads": so.inter_op_num_threads, "execution_mode": str(so.execution_mode),
               "providers": ["CPUExecutionProvider"], "warmup_calls": a.warmup,
               "session.intra_op.allow_spinning": so.get_session_config_entry("session.intra_op.allow_spinning")}
    with open(a.out, "w") as f:
        json.dump(dict(result, onnxruntime=ort.__version__, options=options, rows=rows), f)


if __name__ == "__main__":
    main()
