#!/usr/bin/env python3
"""tddm under mpirun (issue 19): K ranks train the same bits as one process with the same shard count
(K = 1, 2, 4 at 8 shards), resume under another K, sharded simulation gives the one-process summary, a
sweep under mpirun writes the one-process ledger once, a rank that cannot take its share or is killed
ends the whole job with tddm's own line.

    test_mpi.py BUILD/tddm            (exit 77 = skipped: no mpirun)
"""
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time

import h5py
import numpy as np

TDDM = os.path.abspath(sys.argv[1])
ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
MPIRUN = shutil.which("mpirun")
if not MPIRUN:
    print("skipped: no mpirun (tools/setup.sh installs openmpi-bin)")
    sys.exit(77)

ENV = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1", OMP_NUM_THREADS="1",
           OMPI_MCA_rmaps_base_oversubscribe="1")
TMP = tempfile.mkdtemp(prefix="tddm_mpi_")
TIMING = {"samples_per_s", "comm_s_per_step", "exchange_s_per_step", "ranks", "wall_seconds", "planner_seconds", "sim_seconds", "jobs"}
failures = []


def check(ok, what, detail=""):
    print(("ok   " if ok else "FAIL ") + what + ("" if ok or not detail else f": {detail}"))
    if not ok:
        failures.append(what)


def run(ranks, args, timeout=300):
    cmd = ([MPIRUN, "-np", str(ranks), TDDM] if ranks else [TDDM]) + args
    return subprocess.run(cmd, cwd=ROOT, env=ENV, capture_output=True, text=True, timeout=timeout)


def train_args(out, *extra):
    return ["train", "--config", "configs/train/tiny.json", "--out", out, f"data.cache={TMP}/cache", "steps=24", "shards=8",
            "threads=1", "log.every=4", "log.val_every=12", "log.checkpoint_every=12", "log.progress=false", *extra]


def metrics(run_dir):
    with open(os.path.join(run_dir, "metrics.jsonl")) as f:
        return [{k: v for k, v in json.loads(line).items() if k not in TIMING} for line in f if line.strip()]


def weights(run_dir):
    out = {}
    with h5py.File(os.path.join(run_dir, "checkpoint.h5"), "r") as f:
        f.visititems(lambda name, d: out.__setitem__(name, d[()]) if isinstance(d, h5py.Dataset) else None)
    return out


def same_weights(a, b):
    return a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)


# ---- training: the bits of one process for K = 1, 2, 4 ----
one = run(0, train_args(f"{TMP}/one"))
check(one.returncode == 0, "one process trains", one.stderr.strip()[-300:])
ref_metrics, ref_weights = metrics(f"{TMP}/one"), weights(f"{TMP}/one")
for k in (1, 2, 4):
    r = run(k, train_args(f"{TMP}/k{k}"))
    check(r.returncode == 0, f"{k} ranks train", r.stderr.strip()[-300:])
    if r.returncode == 0:
        check(metrics(f"{TMP}/k{k}") == ref_metrics, f"{k} ranks: the loss curve and validation of one process, bit for bit")
        check(same_weights(weights(f"{TMP}/k{k}"), ref_weights), f"{k} ranks: weights, EMA and AdamW moments bit-identical")
        check(r.stdout.count("after 24 steps") == 1, f"{k} ranks: only rank 0 prints the result")

# ---- resume under another rank count ----
r = run(2, train_args(f"{TMP}/resumed") + ["--stop-after", "12"])
check(r.returncode == 0, "2 ranks stop after 12 steps")
r = run(4, ["train", "--resume", f"{TMP}/resumed", "log.progress=false"])
check(r.returncode == 0, "4 ranks resume it", r.stderr.strip()[-300:])
if r.returncode == 0:
    check(metrics(f"{TMP}/resumed") == ref_metrics and same_weights(weights(f"{TMP}/resumed"), ref_weights),
          "stopped under 2 ranks, resumed under 4: the uninterrupted one-process run")

# ---- a rank count that does not divide the shards: one line naming the rank, the job ends ----
r = run(3, train_args(f"{TMP}/three"))
# Every rank finds it; whichever aborts first ends the others, so any of them may be the one that speaks.
check(r.returncode != 0 and re.search(r"tddm: error: rank [0-2] of 3: train: 8 shards cannot be split evenly over 3 ranks",
                                      r.stderr) is not None,
      "8 shards over 3 ranks is refused, naming the rank", r.stderr.strip()[-300:])

# ---- sharded simulation: the one-process summary and results ----
scenarios = f"{TMP}/cache/world-11-42/scenarios.h5"
sim = {}
for k in (0, 2):
    out = f"{TMP}/sim{k}"
    r = run(k, ["simulate", "--planner", "idm", "--scenarios", scenarios, "--limit", "7", "--mode", "r", "--out", out,
                "--jobs", "1", "--renders", "0"])
    check(r.returncode == 0, f"simulate with {k or 1} process(es)", r.stderr.strip()[-300:])
    with open(f"{out}/summary.json") as f:
        summary = {key: v for key, v in json.load(f).items() if key not in TIMING}
    with open(f"{out}/results.jsonl") as f:
        results = [{key: v for key, v in json.loads(line).items() if key not in TIMING} for line in f]
    sim[k] = (summary, results)
check(sim[0] == sim[2], "2 ranks simulate: the same summary (score, intervals, types) and per-scenario results")

# ---- a sweep under mpirun: the ledger of one process, written once ----
four = f"{TMP}/four"
r = run(0, ["generate", "--out", four, "--scenarios", "4", "--seed", "5", "--jobs", "1"])
check(r.returncode == 0, "4 scenarios to sweep on", r.stderr.strip()[-300:])
with open(os.path.join(ROOT, "configs/train/tiny.json")) as f:
    base = json.load(f)
base["model"] = os.path.join(ROOT, "configs/model/tiny.json")
base["data"]["cache"] = f"{TMP}/cache"
base.update({"steps": 8, "shards": 8, "threads": 1, "log": {"every": 4, "val_every": 8, "checkpoint_every": 8,
                                                            "progress": False}})
with open(f"{TMP}/sweep_base.json", "w") as f:
    json.dump(base, f)
ledgers = {}
for k in (0, 2):
    out = f"{TMP}/sweep{k}"
    r = run(k, ["sweep", "--config", f"{TMP}/sweep_base.json", "--grid", "inference.cfg_scale=1.0,1.5", "--seeds", "1",
                "--eval", f"{four}/scenarios.h5", "--out", out, "--jobs", "1", "--quiet"], timeout=600)
    check(r.returncode == 0, f"sweep with {k or 1} process(es)", r.stderr.strip()[-300:])
    if r.returncode == 0:
        check(r.stdout.count("ledger lines appended") == 1, f"sweep with {k or 1} process(es): one final line")
        with open(f"{out}/ledger.jsonl") as f:
            lines = [json.loads(line) for line in f if line.strip()]
        ledgers[k] = [{key: v for key, v in l.items() if key not in ("train_seconds", "eval_seconds", "trained", "resumed",
                                                                      "samples_per_s")} for l in lines]
if len(ledgers) == 2:
    check(len(ledgers[2]) == 2, "2 ranks: one ledger line per cell, not one per rank", f"{len(ledgers[2])} lines")
    check(ledgers[0] == ledgers[2], "2 ranks: the ledger of one process (scores per scenario and mode, bit for bit)")

# ---- a killed rank ends the job, with tddm's own line, and the checkpoint stays valid ----
kill_dir = f"{TMP}/killed"
p = subprocess.Popen([MPIRUN, "-np", "2", TDDM] + train_args(kill_dir, "steps=100000", "log.checkpoint_every=4"), cwd=ROOT,
                     env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
deadline = time.time() + 120
while time.time() < deadline and not os.path.exists(f"{kill_dir}/checkpoint.h5"):
    time.sleep(0.5)


def rank_pid(rank):
    for pid in os.listdir("/proc"):
        try:
            with open(f"/proc/{pid}/environ", "rb") as f:
                env = f.read().split(b"\0")
            with open(f"/proc/{pid}/cmdline", "rb") as f:
                cmd = f.read()
        except (OSError, ValueError):
            continue
        if kill_dir.encode() in cmd and f"OMPI_COMM_WORLD_RANK={rank}".encode() in env:
            return int(pid)
    return None


victim = rank_pid(1)
check(victim is not None, "found rank 1's process")
if victim:
    killed_at = time.time()
    os.kill(victim, signal.SIGKILL)
    try:
        _, err = p.communicate(timeout=30)
        check(p.returncode != 0, f"the job ends within 30 s ({time.time() - killed_at:.1f} s), non-zero exit")
        check("tddm: error: rank 0 of 2:" in err, "rank 0 reports tddm's own one line")
    except subprocess.TimeoutExpired:
        p.kill()
        check(False, "the job ends within 30 s of a killed rank")
    r = run(0, ["train", "--resume", kill_dir, "--stop-after", "1", "log.progress=false"])
    check(r.returncode == 0, "its last checkpoint resumes", r.stderr.strip()[-300:])
else:
    p.kill()

shutil.rmtree(TMP, ignore_errors=True)
print(f"{len(failures)} failure(s)")
sys.exit(1 if failures else 0)
