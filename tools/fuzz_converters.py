#!/usr/bin/env python3
"""A mutation fuzzer for the Python converters' readers (tools/fuzz.sh runs it):

    python3 tools/fuzz_converters.py convert_npz|convert_scenarionet SECONDS [--work DIR] [--seed S]
    python3 tools/fuzz_converters.py --write-seeds tests/fuzz/corpus

Inputs are the committed seeds (tests/fuzz/corpus/NAME) mutated at the byte level (bit flips,
interesting bytes, inserted, deleted and duplicated runs, truncation) and, for pickles, at the structure
level too (a random leaf of the unpickled scene replaced by a value of another kind: None, NaN, a
huge or negative number, an empty or mis-shaped array, a string) and pickled again. Each input is
read the way the converter reads a file (convert_npz.read_sample; convert_scenarionet.convert_scene
and scenario_rows, which is everything but the HDF5 write).

A finding (saved as DIR/crash-<sha1>.bin with its traceback in .txt, and exit 1):
  - an exception other than the converter's ConvertError: the CLI's safety net would still print one
    line, but one that names a Python exception instead of the key at fault;
  - a ConvertError over several lines or that does not name the file;
  - an input that takes more than 10 s (a hang or an allocation the checks missed).
Not coverage-guided (atheris is not packaged for this Python); coverage is reported as the share of
the converter module's lines that the inputs reached (traced on every 50th input).
"""
import argparse
import hashlib
import io
import math
import os
import pickle
import random
import sys
import tempfile
import time
import traceback
import warnings

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
ROOT = os.path.dirname(HERE)
SLOW_S = 10.0
REPORT_S = 600.0
INTERESTING = [0, 1, 0x7F, 0x80, 0xFF, 0x00, 0x41]


# ---- seeds ----

def npz_seed(rng, compressed):
    import convert_npz
    sample = {}
    for name, shape, is_bool in convert_npz.KEYS:
        a = np.zeros(shape, np.uint8 if is_bool else np.float32)
        if len(shape) >= 2:
            a[: min(2, shape[0])] = 1 if is_bool else rng.normal(0, 5, a[: min(2, shape[0])].shape)
        elif shape:
            a[:] = 1 if is_bool else rng.normal(0, 5, shape)
        sample[name] = a
    sample["map_name"] = np.array("us-nv-las-vegas-strip")
    sample["token"] = np.array("00000000000000ab")
    buf = io.BytesIO()
    (np.savez_compressed if compressed else np.savez)(buf, **sample)
    return buf.getvalue()


def scenarionet_seed():
    """A small scene as ScenarioNet writes them: the ego and one car driving along two lanes, a light."""
    T = 120
    t = np.arange(T) * 0.1
    def track(x0, y0, v, kind):
        pos = np.stack([x0 + v * t, np.full(T, y0), np.zeros(T)], axis=1)
        return {"type": kind, "state": {"position": pos, "heading": np.zeros(T), "velocity": np.stack([np.full(T, v), np.zeros(T)], 1),
                                        "length": np.full((T, 1), 4.5), "width": np.full((T, 1), 1.9), "valid": np.ones(T, bool)},
                "metadata": {}}
    xs = np.linspace(-20, 200, 111)
    lane = lambda y: {"type": "LANE_SURFACE_STREET", "polyline": np.stack([xs, np.full_like(xs, y), np.zeros_like(xs)], 1),
                      "width": np.full((len(xs), 2), 1.75), "speed_limit_kmh": 50.0, "entry_lanes": [], "exit_lanes": []}
    states = ["LANE_STATE_GO"] * 60 + ["LANE_STATE_STOP"] * 60  # a list, as ScenarioNet stores it
    return pickle.dumps({
        "id": "synthetic-0", "length": T, "version": "2", "metadata": {"dataset": "waymo", "sdc_id": "ego", "map": "synthetic"},
        "tracks": {"ego": track(0.0, 0.0, 8.0, "VEHICLE"), "7": track(20.0, 3.5, 7.0, "VEHICLE")},
        "map_features": {"1": lane(0.0), "2": lane(3.5),
                         "9": {"type": "CROSSWALK", "polygon": np.array([[60.0, -3], [64, -3], [64, 6], [60, 6]])}},
        "dynamic_map_states": {"5": {"lane": "1", "stop_point": np.array([100.0, 0.0, 0.0]),
                                     "state": {"object_state": states}}},
    }, protocol=4)


def write_seeds(corpus):
    rng = np.random.default_rng(0)
    os.makedirs(os.path.join(corpus, "convert_npz"), exist_ok=True)
    os.makedirs(os.path.join(corpus, "convert_scenarionet"), exist_ok=True)
    for name, blob in [("convert_npz/sample-compressed.npz", npz_seed(rng, True)), ("convert_npz/sample-stored.npz", npz_seed(rng, False)),
                       ("convert_scenarionet/synthetic.pkl", scenarionet_seed())]:
        with open(os.path.join(corpus, name), "wb") as f:
            f.write(blob)
        print(f"wrote {name} ({len(blob)} bytes)")


# ---- mutations ----

def mutate_bytes(rng, data):
    b = bytearray(data)
    for _ in range(rng.choice([1, 1, 2, 4, 8])):
        op = rng.randrange(7)
        n = len(b)
        if n == 0:
            b = bytearray(rng.randbytes(rng.randrange(1, 64)))
            continue
        i = rng.randrange(n)
        if op == 0:
            b[i] ^= 1 << rng.randrange(8)
        elif op == 1:
            b[i] = rng.choice(INTERESTING)
        elif op == 2:  # a little-endian integer overwritten with an extreme one
            v = rng.choice([0, 1, 0xFFFFFFFF, 0x7FFFFFFF, 0x80000000, 10 ** 11]).to_bytes(8, "little")[: rng.choice([2, 4, 8])]
            b[i:i + len(v)] = v
        elif op == 3:
            del b[i:i + rng.randrange(1, 64)]
        elif op == 4:
            b[i:i] = rng.randbytes(rng.randrange(1, 32))
        elif op == 5:
            j = rng.randrange(n)
            b[i:i] = b[j:j + rng.randrange(1, 128)]
        else:
            del b[rng.randrange(n):]
    return bytes(b)


def leaves(obj, path=()):
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield from leaves(v, path + (k,))
    elif isinstance(obj, list) and len(obj) < 16:
        for i, v in enumerate(obj):
            yield from leaves(v, path + (i,))
    yield path


def replacement(rng, old):
    choices = [None, float("nan"), float("inf"), -1, 0, 10 ** 12, "", "x", [], {}, np.zeros(0), np.full(3, np.nan),
               np.zeros((2, 1)), np.zeros((5, 7)), True, "LANE_SURFACE_STREET", "CROSSWALK", "STOP_SIGN"]
    if isinstance(old, np.ndarray) and old.size:
        a = old.copy()
        kind = rng.randrange(4)
        if kind == 0 and a.dtype.kind == "f":
            a.reshape(-1)[rng.randrange(a.size)] = rng.choice([np.nan, np.inf, 1e30])
            return a
        if kind == 1:
            return a[: rng.randrange(a.shape[0])]
        if kind == 2:
            return a.astype(np.float32) if a.dtype.kind != "O" else a
        return a.reshape(-1)
    return rng.choice(choices)


def mutate_structure(rng, scene):
    import copy
    s = copy.deepcopy(scene)
    for _ in range(rng.choice([1, 1, 2, 3])):
        paths = [p for p in leaves(s) if p]
        if not paths:
            break
        p = rng.choice(paths)
        parent = s
        for k in p[:-1]:
            parent = parent[k]
        if rng.random() < 0.15 and isinstance(parent, dict):
            del parent[p[-1]]
        else:
            parent[p[-1]] = replacement(rng, parent[p[-1]])
    return pickle.dumps(s, protocol=4)


# ---- running ----

class Target:
    def __init__(self, name):
        self.name = name
        if name == "convert_npz":
            import convert_npz as module
            self.read = lambda path: module.read_sample(path)
            self.suffix = ".npz"
        else:
            import convert_scenarionet as module
            self.read = lambda path: module.scenario_rows(module.convert_scene(path))
            self.suffix = ".pkl"
        self.module = module
        self.error = module.ConvertError


def executable_lines(path):
    import dis
    with open(path) as f:
        code = compile(f.read(), path, "exec")
    lines, todo = set(), [code]
    while todo:
        c = todo.pop()
        lines.update(l for _, _, l in c.co_lines() if l is not None)
        todo.extend(k for k in c.co_consts if hasattr(k, "co_lines"))
    return lines


def run(name, seconds, work, seed, runs=None):
    target = Target(name)
    warnings.simplefilter("ignore")  # numpy's RuntimeWarnings on NaN input are expected, not findings
    seeds_dir = os.path.join(ROOT, "tests", "fuzz", "corpus", name)
    seeds = [open(os.path.join(seeds_dir, f), "rb").read() for f in sorted(os.listdir(seeds_dir))]
    if not seeds:
        raise SystemExit(f"fuzz_converters.py: no seeds in {seeds_dir} (--write-seeds)")
    scenes = [pickle.loads(s) for s in seeds] if name == "convert_scenarionet" else []
    os.makedirs(work, exist_ok=True)
    rng = random.Random(seed)
    module_file = os.path.abspath(target.module.__file__)
    reached, all_lines = set(), executable_lines(module_file)

    def tracer(frame, event, arg):
        if frame.f_code.co_filename == module_file:
            reached.add(frame.f_lineno)
            return tracer
        return None

    tmpdir = "/dev/shm" if os.path.isdir("/dev/shm") else tempfile.gettempdir()
    path = os.path.join(tmpdir, f"tddm-fuzz-{os.getpid()}{target.suffix}")
    # Inputs run in this process: one that crashes the interpreter itself (a segfault inside numpy)
    # ends the run without a report, and is then the file left at this path.
    print(f"fuzz {name}: each input is written to {path} before it runs", flush=True)
    findings, sites, execs, errors = 0, set(), 0, 0
    start = last_report = time.monotonic()
    while time.monotonic() - start < seconds and (runs is None or execs < runs):
        if time.monotonic() - last_report > REPORT_S:  # a run that dies still leaves its count
            last_report = time.monotonic()
            print(f"fuzz {name}: {execs} executions, {findings} findings after {last_report - start:.0f} s", flush=True)
        if scenes and rng.random() < 0.5:
            data = mutate_structure(rng, rng.choice(scenes))
        else:
            data = mutate_bytes(rng, rng.choice(seeds))
        with open(path, "wb") as f:
            f.write(data)
        traced = execs % 50 == 0
        if traced:
            sys.settrace(tracer)
        t0 = time.monotonic()
        problem = None
        try:
            target.read(path)
        except target.error as e:
            errors += 1
            msg = str(e)
            if "\n" in msg or path not in msg:
                problem = f"ConvertError that is not one line naming the file: {msg!r}"
        except Exception as e:
            tb = traceback.extract_tb(e.__traceback__)
            site = next((f"{os.path.basename(fr.filename)}:{fr.lineno}" for fr in reversed(tb) if fr.filename == module_file), "?")
            key = (type(e).__name__, site)
            if key not in sites:
                sites.add(key)
                problem = f"{type(e).__name__} at {site} (not a ConvertError): {e}\n{traceback.format_exc()}"
        finally:
            if traced:
                sys.settrace(None)
        took = time.monotonic() - t0
        if problem is None and took > SLOW_S:
            problem = f"slow input: {took:.1f} s"
        if problem is not None:
            findings += 1
            digest = hashlib.sha1(data).hexdigest()
            with open(os.path.join(work, f"crash-{digest}.bin"), "wb") as f:
                f.write(data)
            with open(os.path.join(work, f"crash-{digest}.txt"), "w") as f:
                f.write(problem + "\n")
            print(f"fuzz {name}: finding: {problem.splitlines()[0]} (saved {work}/crash-{digest}.bin)", file=sys.stderr)
        execs += 1
    os.remove(path) if os.path.exists(path) else None
    took = time.monotonic() - start
    cov = len(reached & all_lines)
    print(f"fuzz {name}: {execs} executions in {took:.0f} s ({execs / took:.0f}/s), coverage {cov} of {len(all_lines)} lines "
          f"of {os.path.basename(module_file)}, {errors} clean errors, findings {findings}")
    return 1 if findings else 0


def replay(name, folders):
    """Every input of the folders (the seeds, and the findings kept in tests/fuzz/regressions/NAME)
    must convert or end in a ConvertError naming the file, on one line."""
    target = Target(name)
    warnings.simplefilter("ignore")
    files = sorted(os.path.join(d, f) for d in folders if os.path.isdir(d) for f in os.listdir(d))
    bad = 0
    for path in files:
        try:
            target.read(path)
        except target.error as e:
            if "\n" in str(e) or path not in str(e):
                bad += 1
                print(f"{path}: ConvertError that is not one line naming the file: {e!r}", file=sys.stderr)
        except Exception as e:
            bad += 1
            print(f"{path}: {type(e).__name__} (not a ConvertError): {e}", file=sys.stderr)
    print(f"replayed {len(files)} inputs through {name}, {bad} not clean")
    return 1 if bad or not files else 0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("name", nargs="?", choices=["convert_npz", "convert_scenarionet"])
    ap.add_argument("seconds", nargs="?", type=int)
    ap.add_argument("--work", default=None, help="where findings go (default runs/fuzz/NAME)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--runs", type=int, default=None, help="stop after this many executions (or SECONDS, whichever first)")
    ap.add_argument("--write-seeds", metavar="CORPUS", help="write the seed files into CORPUS/NAME and stop")
    ap.add_argument("--replay", nargs="+", metavar="DIR", help="replay the inputs of these folders through NAME and stop")
    args = ap.parse_args(argv)
    if args.replay:
        if args.name is None:
            ap.error("--replay needs NAME")
        return replay(args.name, args.replay)
    if args.write_seeds:
        write_seeds(args.write_seeds)
        return 0
    if args.name is None or args.seconds is None or args.seconds < 1:
        ap.error("NAME and SECONDS (>= 1) are required")
    return run(args.name, args.seconds, args.work or os.path.join("runs", "fuzz", args.name), args.seed,
               args.runs)


if __name__ == "__main__":
    sys.exit(main())
