#!/usr/bin/env python3
"""Crash safety (issue 20): a training killed with SIGKILL at random moments resumes to the bits of an
uninterrupted run; a full disk (simulated with RLIMIT_FSIZE, as a write that fails with EFBIG) ends
every writer with one line and exit 1, leaves no temporary behind, and never replaces a good file.

    test_crash_safety.py BUILD/tddm
"""
import glob
import hashlib
import json
import os
import random
import resource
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
TMP = tempfile.mkdtemp(prefix="tddm_crash_")
ENV = dict(os.environ, OMP_NUM_THREADS="1")
failures = []


def check(ok, what, detail=""):
    print(("ok   " if ok else "FAIL ") + what + ("" if ok or not detail else f": {detail}"))
    if not ok:
        failures.append(what)


def disk_of(limit_bytes):
    """A child whose files cannot grow past limit_bytes: writes beyond fail with EFBIG, as on a full disk."""
    def limit():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # the write fails instead of killing the process
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit_bytes, limit_bytes))
    return limit


def tddm(args, limit=None, timeout=600):
    return subprocess.run([TDDM] + args, cwd=ROOT, env=ENV, capture_output=True, text=True, timeout=timeout,
                          preexec_fn=disk_of(limit) if limit else None)


def last_line(r):
    lines = [l for l in r.stderr.splitlines() if l.strip() and "[" not in l[:30]]
    return lines[-1] if lines else ""


def one_error_line(r):
    lines = [l for l in r.stderr.splitlines() if l.startswith("tddm: error: ")]
    return r.returncode == 1 and len(lines) == 1 and "HDF5-DIAG" not in r.stderr


def temporaries(folder):
    return [p for p in glob.glob(os.path.join(folder, "**", "*.tmp*"), recursive=True)]


def sha(path):
    with open(path, "rb") as f:
        return hashlib.sha256(f.read()).hexdigest()


def weights(run_dir):
    out = {}
    with h5py.File(os.path.join(run_dir, "checkpoint.h5"), "r") as f:
        f.visititems(lambda name, d: out.__setitem__(name, d[()]) if isinstance(d, h5py.Dataset) else None)
    return out


def train_args(out, *extra):
    return ["train", "--config", "configs/train/tiny.json", "--out", out, f"data.cache={TMP}/cache", "steps=60",
            "threads=1", "log.every=5", "log.val_every=30", "log.checkpoint_every=5", "log.progress=false", *extra]


# ---- SIGKILL at random moments, resume, the same bits as never killed ----
r = tddm(train_args(f"{TMP}/whole"))
check(r.returncode == 0, "an uninterrupted run", r.stderr[-300:])
whole = weights(f"{TMP}/whole")


def seconds_per_metrics_line(run):
    """How long this machine takes for one log interval (5 steps), from the run's own throughput."""
    with open(f"{run}/metrics.jsonl") as f:
        rows = [json.loads(l) for l in f if '"samples_per_s"' in l]
    rates = sorted(r["samples_per_s"] for r in rows)
    return 5 * (rows[-1]["samples"] / rows[-1]["step"]) / rates[len(rates) // 2]


# Kills land within about three log intervals of progress: a fixed delay let a fast machine finish
# the whole run before the first kill (a 60-step run takes 0.9 s on an AVX-512 EPYC).
kill_window = 3 * seconds_per_metrics_line(f"{TMP}/whole")
rng = random.Random(20)
run_dir = f"{TMP}/killed"
kills = 0


def metric_lines():
    try:
        with open(f"{run_dir}/metrics.jsonl") as f:
            return sum(1 for l in f if l.strip())
    except OSError:
        return 0


finished = False
for attempt in range(8):
    args = train_args(run_dir) if not os.path.exists(f"{run_dir}/checkpoint.h5") else \
        ["train", "--resume", run_dir, "log.progress=false"]
    seen = metric_lines()
    p = subprocess.Popen([TDDM] + args, cwd=ROOT, env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    # Kill at a random moment after the run has made progress (a new metrics line: a checkpoint
    # is written every 5 steps too), whatever the machine's speed.
    deadline = time.time() + 120
    while p.poll() is None and metric_lines() <= seen and time.time() < deadline:
        time.sleep(0.05)
    time.sleep(rng.uniform(0.0, kill_window))
    if p.poll() is not None:
        finished = p.returncode == 0
        break
    p.send_signal(signal.SIGKILL)
    p.wait()
    kills += 1
    if os.path.exists(f"{run_dir}/checkpoint.h5"):
        try:
            weights(run_dir)
        except OSError as e:
            check(False, f"kill {kills}: the checkpoint under its final name reads", str(e))
check(kills >= 2, f"killed {kills} times with SIGKILL")
r = tddm(["train", "--resume", run_dir, "log.progress=false"])  # a no-op if already at the end
check(r.returncode == 0, "the killed run resumes to its end", r.stderr[-300:])
killed = weights(run_dir)
check(killed.keys() == whole.keys() and all(np.array_equal(killed[k], whole[k]) for k in whole),
      "killed and resumed: weights, EMA and moments of the uninterrupted run, bit for bit")
def parses(path):
    import json
    try:
        with open(path) as f:
            if path.endswith(".jsonl"):
                [json.loads(l) for l in f if l.strip()]
            else:
                json.load(f)
        return True
    except (OSError, ValueError):
        return False


check(all(parses(f"{run_dir}/{n}") for n in ("config.json", "files.json", "metrics.jsonl")),
      "after the kills every file under its final name is whole (config, files, metrics lines)")

# ---- a full disk: one line, exit 1, nothing half-written, nothing good replaced ----
gen = f"{TMP}/gen"
r = tddm(["generate", "--out", gen, "--scenarios", "20", "--seed", "5", "--jobs", "1"], limit=150_000)
check(one_error_line(r) and "write failed" in last_line(r), "generate on a full disk: one line, exit 1", r.stderr[-400:])
check(not os.path.exists(f"{gen}/scenarios.h5") and not os.path.exists(f"{gen}/scenes.h5") and not temporaries(gen),
      "generate on a full disk: no scenario file, no scenes file, no temporary", str(os.listdir(gen) if os.path.exists(gen) else ""))

good = f"{TMP}/whole/checkpoint.h5"
before = sha(good)
r = tddm(["train", "--resume", f"{TMP}/whole", "steps=70", "log.progress=false"], limit=20_000)
check(one_error_line(r), "a checkpoint on a full disk: one line, exit 1", r.stderr[-400:])
check(sha(good) == before and not temporaries(f"{TMP}/whole"), "the previous checkpoint is untouched, no temporary left")

model = f"{TMP}/model"
r = tddm(["export", "--run", f"{TMP}/whole", "--out", model], limit=50_000)
check(one_error_line(r), "export on a full disk: one line, exit 1", r.stderr[-400:])
check(not os.path.exists(model) and not glob.glob(model + ".tmp*"), "export on a full disk: no model folder, no temporary")

scenarios = f"{TMP}/cache/world-11-42/scenarios.h5"
sim = f"{TMP}/sim"
r = tddm(["simulate", "--planner", "idm", "--scenarios", scenarios, "--limit", "4", "--out", sim, "--jobs", "1",
          "--renders", "0"], limit=2_000)
check(one_error_line(r), "simulate on a full disk: one line, exit 1", r.stderr[-400:])
check(not temporaries(sim), "simulate on a full disk: no temporary left", str(temporaries(sim)))

# ---- SIGKILL during generate (inside its writers), then a rerun: complete, and no litter ----
gen = f"{TMP}/gen_killed"
p = subprocess.Popen([TDDM, "generate", "--out", gen, "--scenarios", "60", "--seed", "6", "--jobs", "1"], cwd=ROOT, env=ENV,
                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
deadline = time.time() + 120
while p.poll() is None and not temporaries(gen) and time.time() < deadline:
    time.sleep(0.02)
time.sleep(0.3)
p.send_signal(signal.SIGKILL)
p.wait()
left = temporaries(gen)
check(not os.path.exists(f"{gen}/scenarios.h5") or not left, "killed generate: no file under a final name while writing")
r = tddm(["generate", "--out", gen, "--scenarios", "60", "--seed", "6", "--jobs", "1"])
check(r.returncode == 0 and os.path.exists(f"{gen}/scenes.h5"), "generate reruns to completion", r.stderr[-300:])
check(bool(left) and not temporaries(gen), f"the rerun removed the killed run's temporaries ({len(left)} of them)",
      str(temporaries(gen)))

# ---- an export killed before its rename leaves a folder: the next export removes it ----
dead = subprocess.Popen(["true"])
dead.wait()  # a process id that no longer runs
stale = f"{TMP}/model2.tmp.{dead.pid}"
os.makedirs(stale)
r = tddm(["export", "--run", f"{TMP}/whole", "--out", f"{TMP}/model2"])
check(r.returncode == 0 and not os.path.exists(stale), "export removes a killed export's temporary folder", r.stderr[-300:])

shutil.rmtree(TMP, ignore_errors=True)
print(f"{len(failures)} failure(s)")
sys.exit(1 if failures else 0)
