#!/usr/bin/env python3
"""The command line as a user meets it: bad input gives one line on stderr naming the file or key and
exit 1, with nothing written under the final name; SIGINT during training saves a checkpoint and exits
cleanly; a run resumed from it finishes; tddm info reads model and training configs."""
import json
import os
import signal
import subprocess
import sys
import tempfile
import time

TDDM = sys.argv[1]
ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
TMP = tempfile.mkdtemp(prefix="tddm_cli_")
failures = []


def run(*args, **kw):
    return subprocess.run([TDDM, *args], cwd=ROOT, capture_output=True, text=True, **kw)


def expect_error(args, needle, what):
    r = run(*args)
    lines = [l for l in r.stderr.strip().splitlines() if l.strip()]
    ok = r.returncode == 1 and len(lines) == 1 and needle in lines[0]
    print("%s %s: exit %d, stderr %r" % ("ok  " if ok else "FAIL", what, r.returncode, r.stderr.strip()[:200]))
    if not ok:
        failures.append(what)


def write(name, obj):
    path = os.path.join(TMP, name)
    with open(path, "w") as f:
        f.write(obj if isinstance(obj, str) else json.dumps(obj))
    return path


expect_error(["info", "--config", "/nonexistent/model.json"], "/nonexistent/model.json", "missing config file")
expect_error(["info", "--config", write("bad.json", "{ not json")], "bad.json", "corrupt JSON")
expect_error(["info", "--config", write("m.json", {"decoder": {"segmnets": 4}})], "decoder.segmnets", "misspelt model key")
expect_error(["info", "--config", write("m2.json", {"decoder": {"segments": 3}})], "decoder.segments", "segments not dividing 80")
expect_error(["train", "--config", write("t.json", {"data": {"train": ["x.h5"]}, "steps": 5, "optimiser": {}})], "optimiser",
             "misspelt training key")
expect_error(["train", "--config", write("t2.json", {"data": {"train": ["/nonexistent/scenes.h5"], "stats": "diffusion_planner",
                                                              "anchors": "/nonexistent/a.h5"}, "steps": 5,
                                                     "out": os.path.join(TMP, "run_missing")})],
             "/nonexistent", "missing data file")
out = os.path.join(TMP, "exported")
expect_error(["export", "--run", "/nonexistent/run", "--out", out], "/nonexistent/run", "missing run folder")
expect_error(["split", "--name", "val14", "--out", os.path.join(TMP, "v"), "--world-version", "0"], "world version '0'",
             "a world version this build does not make")
if os.path.exists(out):
    failures.append("export left a folder behind")

# SIGINT during training: a checkpoint, a clean exit, then --resume finishes the run.
world = os.path.join(TMP, "world")
subprocess.run([TDDM, "generate", "--out", world, "--scenarios", "14", "--seed", "4", "--jobs", "2"], check=True,
               capture_output=True)
scenes = os.path.join(world, "scenes.h5")

# simulate --only: exactly the listed scenarios, in the listed order; an unknown id is named.
scenarios = os.path.join(world, "scenarios.h5")
first = os.path.join(TMP, "sim_first")
subprocess.run([TDDM, "simulate", "--planner", "constant-velocity", "--scenarios", scenarios, "--out", first, "--limit", "3",
                "--renders", "0"], check=True, capture_output=True)
ids = [json.loads(l)["id"] for l in open(os.path.join(first, "results.jsonl"))]
picked = os.path.join(TMP, "sim_only")
r = run("simulate", "--planner", "constant-velocity", "--scenarios", scenarios, "--out", picked, "--renders", "0",
        "--only", "%s,%s" % (ids[2], ids[0]))
got = [json.loads(l)["id"] for l in open(os.path.join(picked, "results.jsonl"))] if r.returncode == 0 else []
ok = got == [ids[2], ids[0]]
print("%s simulate --only runs the listed scenarios in order: %s" % ("ok  " if ok else "FAIL", got))
if not ok:
    failures.append("simulate --only")
expect_error(["simulate", "--planner", "idm", "--scenarios", scenarios, "--out", os.path.join(TMP, "sim_bad"), "--only",
              "no-such-id"], "no-such-id", "simulate --only with an unknown id")
expect_error(["simulate", "--planner", "idm", "--scenarios", scenarios, "--out", os.path.join(TMP, "sim_bad"), "--only",
              ids[0], "--limit", "2"], "--limit", "simulate --only with --limit")
expect_error(["plan", "--model", "/nonexistent/model", "--scenes", scenes], "/nonexistent/model", "missing model folder")
expect_error(["stats", "--data", write("not_hdf5.h5", "plain text"), "--out", os.path.join(TMP, "s.json")], "not_hdf5.h5",
             "a data file that is not HDF5")
run_dir = os.path.join(TMP, "run")
args = ["train", "--config", "configs/train/tiny.json", "--out", run_dir, 'data.train=["%s"]' % scenes,
        "data.generate.val_scenarios=0", "data.val_samples=16", "steps=100000", "log.every=10", "log.progress=false"]
p = subprocess.Popen([TDDM, *args], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
for _ in range(600):  # wait for the first metrics line, then interrupt
    time.sleep(0.1)
    m = os.path.join(run_dir, "metrics.jsonl")
    if os.path.exists(m) and os.path.getsize(m) > 0:
        break
p.send_signal(signal.SIGINT)
stdout, stderr = p.communicate(timeout=120)
ok = p.returncode == 0 and "stopped early" in stdout and os.path.exists(os.path.join(run_dir, "checkpoint.h5"))
print("%s SIGINT: exit %d, %r" % ("ok  " if ok else "FAIL", p.returncode, stdout.strip()[:200]))
if not ok:
    failures.append("SIGINT")
else:
    r = run("train", "--resume", run_dir, "steps=40", "log.progress=false")
    ok = r.returncode == 0 and "after 40 steps" in r.stdout
    print("%s resume after SIGINT: %r" % ("ok  " if ok else "FAIL", r.stdout.strip()[:200]))
    if not ok:
        failures.append("resume")

# Kept checkpoints, fine-tuning from the exported folder, and its errors.
if "resume" not in failures and "SIGINT" not in failures:
    model_dir = os.path.join(TMP, "model")
    r = run("export", "--checkpoint", run_dir, "--out", model_dir)  # the old name of --run still works
    ok = r.returncode == 0 and json.load(open(os.path.join(model_dir, "config.json")))["format_version"] == 1
    print("%s export writes a versioned model folder" % ("ok  " if ok else "FAIL"))
    if not ok:
        failures.append("export")
    expect_error(["export", "--run", run_dir, "--out", os.path.join(TMP, "m2"), "--step", "7"], "step-7.h5",
                 "export of a step that was not kept")
    tuned = os.path.join(TMP, "tuned")
    r = run("train", "--config", "configs/train/tiny.json", "--init", model_dir, "--out", tuned, 'data.train=["%s"]' % scenes,
            "data.generate.val_scenarios=0", "data.val_samples=16", "steps=5", "log.progress=false")
    ok = r.returncode == 0 and "after 5 steps" in r.stdout
    print("%s train --init from the exported folder: %r" % ("ok  " if ok else "FAIL", (r.stdout + r.stderr).strip()[-200:]))
    if not ok:
        failures.append("init")
    expect_error(["train", "--config", "configs/train/tiny.json", "--init", model_dir, "--out", os.path.join(TMP, "tuned2"),
                  'data.train=["%s"]' % scenes, "data.generate.val_scenarios=0", "model.hidden=24", "steps=5"],
                 "hidden", "--init with another model width")
    expect_error(["train", "--resume", run_dir, "--init", model_dir], "--init", "--init together with --resume")
    # Open loop per scenario, and every plan beside the expert in plans.csv (one row per sample and step).
    ev = os.path.join(TMP, "eval")
    r = run("evaluate", "--model", model_dir, "--scenes", scenes, "--by", "scenario", "--every", "5", "--out", ev)
    rows = json.load(open(os.path.join(ev, "open_loop.json")))["tddm"] if r.returncode == 0 else {}
    with open(os.path.join(ev, "plans.csv")) if r.returncode == 0 else open(os.devnull) as f:
        lines = f.read().splitlines()
    ids = {l.split(",")[1] for l in lines[1:]}
    per = {k: v["samples"] for k, v in rows.items() if k != "all"}
    ok = (r.returncode == 0 and per and set(per) == ids and sum(per.values()) == rows["all"]["samples"]
          and len(lines) == 1 + 80 * rows["all"]["samples"] and lines[0].startswith("sample,scenario_id,frame,t,plan_x"))
    print("%s evaluate --by scenario writes per-scenario rows and plans.csv" % ("ok  " if ok else "FAIL"))
    if not ok:
        failures.append("evaluate --by scenario")
    expect_error(["evaluate", "--model", model_dir, "--scenes", scenes, "--by", "town"], "--by", "evaluate --by an unknown grouping")
    expect_error(["train", "--config", "configs/train/tiny.json", "--init", "/nonexistent/model", "--out",
                  os.path.join(TMP, "tuned3"), 'data.train=["%s"]' % scenes, "steps=5"], "/nonexistent/model",
                 "--init from a folder that does not exist")

# Thread counts far beyond the machine are refused before anything starts (libgomp used to segfault
# near 100 000; 20 000 simulation workers sat silent for a minute), on every command that takes one.
for cmd in (["simulate", "--planner", "idm", "--scenarios", "none.h5", "--jobs", "100000"],
            ["evaluate", "--model", "models/tddm-world", "--scenes", "none.h5", "--jobs", "20000"],
            ["scenes", "--scenarios", "none.h5", "--out", os.path.join(TMP, "s.h5"), "--threads", "100000"],
            ["generate", "--out", os.path.join(TMP, "g"), "--scenarios", "1", "--jobs", "-3"]):
    expect_error(cmd, "--jobs: Value " + cmd[-1], "%s %s %s" % (cmd[0], cmd[-2], cmd[-1]))  # --threads is --jobs' alias
expect_error(["train", "--config", "configs/train/tiny.json", "--out", os.path.join(TMP, "t"), "threads=100000"], "threads",
             "train with threads=100000")
# Counts and levels out of range are refused before anything starts (a 20-digit count became 2^63 - 1
# and started; --deflate 99 failed on a compression thread and aborted).
expect_error(["generate", "--out", os.path.join(TMP, "g"), "--scenarios", "99999999999999999999"], "--scenarios",
             "generate --scenarios with 20 digits")
expect_error(["scenes", "--scenarios", "none.h5", "--out", os.path.join(TMP, "s.h5"), "--deflate", "99"], "--deflate",
             "scenes --deflate 99")

r = run("info", "--config", "configs/train/small.json", "model.hidden=64", "--json")
ok = r.returncode == 0 and json.loads(r.stdout)["parameters"]["total"] > 0
print("%s info on a training config with overrides" % ("ok  " if ok else "FAIL"))
if not ok:
    failures.append("info")
print("%d failure(s)" % len(failures))
sys.exit(1 if failures else 0)
