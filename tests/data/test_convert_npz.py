#!/usr/bin/env python3
"""Tests of tools/convert_npz.py on .npz files written here in Diffusion Planner's layout.

    test_convert_npz.py --tddm BIN

Checks the converted dataset key for key against the inputs, that the C++ reader accepts it
(`tddm stats`), and that each kind of bad file stops the conversion with one line naming the file and
the key, leaving no output.
"""
import argparse
import glob
import io
import json
import os
import subprocess
import sys
import tempfile
import zipfile

try:
    import h5py
    import numpy as np
except ImportError:
    sys.exit(77)

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, "tools"))
import convert_npz  # noqa: E402

CONVERTER = os.path.join(ROOT, "tools", "convert_npz.py")


def check(cond, msg):
    if not cond:
        print(f"FAIL: {msg}", file=sys.stderr)
        sys.exit(1)


def sample(rng, i, with_past):
    """Random content with padding: the first k agents / lanes are set, the rest stay zero."""
    s = {}
    for name, shape, is_bool in convert_npz.KEYS:
        if is_bool:
            s[name] = rng.random(shape) < 0.5
        else:
            a = rng.normal(0, 10, shape).astype(np.float64)  # float64 on purpose: the converter casts
            if len(shape) >= 2 and shape[0] in (32, 70, 25, 5):
                a[rng.integers(1, shape[0]):] = 0  # padding rows
            s[name] = a
    if not with_past:
        del s["ego_agent_past"]
    s["map_name"] = np.array("us-nv-las-vegas-strip")
    s["token"] = np.array(f"{i:016x}")
    return s


def run(inp, out):
    return subprocess.run([sys.executable, CONVERTER, "--in", inp, "--out", out], stdout=subprocess.PIPE,
                          stderr=subprocess.PIPE, text=True)


def good_files(tddm):
    rng = np.random.default_rng(5)
    with tempfile.TemporaryDirectory() as tmp:
        samples = []
        for i in range(150):  # 3 chunks of 64 (the last partial)
            s = sample(rng, i, with_past=i % 2 == 0)
            np.savez(os.path.join(tmp, f"us-nv-las-vegas-strip_{i:016x}.npz"), **s)
            samples.append(s)
        out = os.path.join(tmp, "train.h5")
        r = run(tmp, out)
        check(r.returncode == 0, f"conversion failed: {r.stderr}")
        with h5py.File(out, "r") as f:
            check(f.attrs["format"] == b"tddm.scenes" and f.attrs["schema_version"] == 1, "attributes")
            check(f["lanes"].chunks == (64, 70, 20, 12) and f["lanes"].compression == "gzip", "chunking / compression")
            for name, shape, is_bool in convert_npz.KEYS:
                ds = f[name]
                check(ds.shape == (150,) + shape, f"{name}: shape {ds.shape}")
                check(ds.dtype == (np.uint8 if is_bool else np.float32), f"{name}: dtype {ds.dtype}")
                for i in (0, 1, 63, 64, 149):
                    want = samples[i].get(name, np.zeros(shape))
                    check(np.array_equal(ds[i], want.astype(ds.dtype)), f"{name}: sample {i} differs")
            check(f["scenario_id"].asstr()[7] == f"us-nv-las-vegas-strip_{7:016x}", "scenario_id")
            check(list(f["frame_index"][:3]) == [0, 0, 0], "frame_index")
        stats = os.path.join(tmp, "stats.json")
        r = subprocess.run([tddm, "stats", "--data", out, "--out", stats], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                           text=True)
        check(r.returncode == 0, f"tddm stats rejected the converted file: {r.stderr.strip()}")
        x = np.concatenate([s["ego_agent_future"][:, 0] for s in samples]).astype(np.float32).astype(np.float64)
        got = json.load(open(stats))["trajectory"]
        check(abs(got["mean"][0] - x.mean()) < 1e-3 and abs(got["std"][0] - x.std()) < 1e-3,
              f"tddm stats on the converted file: {got} vs mean {x.mean()}, std {x.std()}")
        print("ok: 150 samples converted, read back key for key and by tddm stats")


def bad_files():
    rng = np.random.default_rng(9)

    def missing(path):
        s = sample(rng, 0, True)
        del s["lanes"]
        np.savez(path, **s)

    def wrong_shape(path):
        s = sample(rng, 0, True)
        s["route_lanes"] = np.zeros((25, 20, 11))
        np.savez(path, **s)

    def nan(path):
        s = sample(rng, 0, True)
        s["neighbor_agents_past"][3, 4, 5] = np.nan
        np.savez(path, **s)

    def not_zip(path):
        open(path, "wb").write(b"PK\x03\x04 this is not really a zip archive")

    def pickled(path):
        s = sample(rng, 0, True)
        s["static_objects"] = np.full((5, 10), {"a": 1}, dtype=object)  # the right shape, but objects
        np.savez(path, **s)

    def bad_flag(path):
        s = sample(rng, 0, True)
        s["lanes_has_speed_limit"] = np.full((70, 1), 2, dtype=np.int64)
        np.savez(path, **s)

    def huge_header(path):
        # The 'lanes' member's header declares 10^11 rows and holds no data: refused before the read.
        s = sample(rng, 0, True)
        del s["lanes"]
        np.savez(path, **s)
        header = io.BytesIO()
        np.lib.format.write_array_header_1_0(header, {"descr": "<f4", "fortran_order": False,
                                                      "shape": (10**11, 20, 12)})
        with zipfile.ZipFile(path, "a") as z:
            z.writestr("lanes.npy", header.getvalue())  # the writer puts the magic string first

    cases = [(huge_header, "key 'lanes' has shape (100000000000, 20, 12), expected (70, 20, 12)"),
             (missing, "key 'lanes' missing"), (wrong_shape, "key 'route_lanes' has shape (25, 20, 11)"),
             (nan, "key 'neighbor_agents_past' has NaN or Inf"), (not_zip, "not a valid .npz file"),
             (pickled, "key 'static_objects' is not plain numeric data"), (bad_flag, "key 'lanes_has_speed_limit' must hold booleans")]
    for make, expected in cases:
        with tempfile.TemporaryDirectory() as tmp:
            for i in range(3):
                np.savez(os.path.join(tmp, f"a_{i}.npz"), **sample(rng, i, True))
            bad = os.path.join(tmp, "b_bad.npz")
            make(bad)
            out = os.path.join(tmp, "out.h5")
            r = run(tmp, out)
            lines = r.stderr.strip().splitlines()
            check(r.returncode == 1, f"{make.__name__}: exit code {r.returncode}")
            check(len(lines) == 1 and bad in lines[0] and expected in lines[0], f"{make.__name__}: error {lines}")
            check(not os.path.exists(out) and not glob.glob(out + ".tmp*"), f"{make.__name__}: output left behind")
            print(f"ok: {make.__name__}: {lines[0]}")


def tddm_rejects_bad_data(tddm):
    """The C++ side: NaN in a converted file, a truncated file, a missing file -> one line, exit 1."""
    rng = np.random.default_rng(2)
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(70):
            np.savez(os.path.join(tmp, f"s_{i:03d}.npz"), **sample(rng, i, True))
        data = os.path.join(tmp, "d.h5")
        check(run(tmp, data).returncode == 0, "conversion")
        with h5py.File(data, "r+") as f:
            f["lanes"][66, 0, 0, 0] = np.inf
        truncated = os.path.join(tmp, "t.h5")
        blob = open(data, "rb").read()
        open(truncated, "wb").write(blob[: len(blob) // 2])
        for path, expected in [(data, "key 'lanes': sample 66 (scenario 'us-nv-las-vegas-strip_0000000000000042' frame 0)"),
                               (truncated, truncated), (os.path.join(tmp, "none.h5"), "none.h5: cannot open")]:
            r = subprocess.run([tddm, "stats", "--data", path, "--out", os.path.join(tmp, "st.json")],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            lines = r.stderr.strip().splitlines()
            check(r.returncode == 1 and len(lines) == 1 and expected in lines[0], f"tddm stats on {path}: {lines}")
            check(not os.path.exists(os.path.join(tmp, "st.json")), "tddm stats left an output behind")
            print(f"ok: {lines[0]}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--tddm", required=True)
    args = ap.parse_args()
    good_files(args.tddm)
    bad_files()
    tddm_rejects_bad_data(args.tddm)
    return 0


if __name__ == "__main__":
    sys.exit(main())
