#!/usr/bin/env python3
"""Diffusion Planner's preprocessed nuPlan samples (.npz, one per sample) -> our scene-tensor dataset.

    python3 tools/convert_npz.py --in DIR --out train.h5 [--scenario-type unlabelled] [--chunk 64]

Every `*.npz` in DIR (sorted by name) must hold the keys of spec section 1 at their shapes
(ego_agent_past may be absent: Diffusion Planner stores none, so it stays zero, i.e. invalid), numeric
and finite, the *_has_speed_limit flags boolean or 0/1. Files are read with allow_pickle=False: an
.npz that smuggles pickled objects is rejected. The output (docs/scene-tensors.md) is written
streaming, a chunk of samples at a time, to a temporary name and renamed when complete; any bad file
stops the conversion with one line naming the file and the key, and no output is left.

Per sample: scenario_id = "<map_name>_<token>" when the file carries those keys (Diffusion Planner's
file naming), else the file name without .npz; frame_index 0 (the sample is its scenario's current
frame); scenario_type from --scenario-type.
"""
import argparse
import glob
import json
import os
import sys

import numpy as np

from h5_text import fixed_strings

try:
    import h5py
except ImportError:
    h5py = None

# The scene schema (names, shapes per sample, dtypes, version) as the C++ declares it once
# (data/scene.cpp); `tddm schema --out data/scene_schema.json` writes this file and a test keeps it current.
SCHEMA_PATH = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "data", "scene_schema.json")


def load_schema(path=SCHEMA_PATH):
    with open(path) as f:
        schema = json.load(f)
    if schema.get("format") != "tddm.scene_schema":
        raise SystemExit(f"{path}: not a tddm scene schema (format {schema.get('format')!r})")
    keys = [(k["name"], tuple(k["shape"]), k["dtype"] == "uint8") for k in schema["keys"]]
    return keys, int(schema["schema_version"])


KEYS, SCHEMA_VERSION = load_schema()
OPTIONAL = {"ego_agent_past"}


class ConvertError(Exception):
    """One line naming the file and the key (whitespace runs, newlines included, become one space:
    numpy's and zipfile's own messages can span lines)."""

    def __init__(self, message):
        super().__init__(" ".join(str(message).split()))


def text_of(value):
    a = np.asarray(value)
    return str(a.item() if a.shape == () else a.reshape(-1)[0])


def npy_shape(npz, name):
    """The shape an .npz member's header declares, read without reading its data."""
    with npz.zip.open(name + ".npy") as member:
        version = np.lib.format.read_magic(member)
        if version == (1, 0):
            shape, _, _ = np.lib.format.read_array_header_1_0(member)
        else:
            shape, _, _ = np.lib.format.read_array_header_2_0(member)
    return shape


def read_sample(path):
    """The keys of one .npz as float32 / uint8 arrays, checked; plus its scenario id."""
    try:
        npz = np.load(path, allow_pickle=False)
    except Exception as e:  # not a zip, truncated, or pickled content (refused)
        raise ConvertError(f"{path}: not a valid .npz file ({e})")
    if not isinstance(npz, np.lib.npyio.NpzFile):
        raise ConvertError(f"{path}: not an .npz archive (a bare .npy array)")
    with npz:
        sample = {}
        for name, shape, is_bool in KEYS:
            if name not in npz.files:
                if name in OPTIONAL:
                    sample[name] = np.zeros(shape, np.float32)
                    continue
                raise ConvertError(f"{path}: key '{name}' missing")
            try:
                declared = npy_shape(npz, name)
                if declared != shape:  # checked before the read: a header may declare 10^11 rows
                    raise ConvertError(f"{path}: key '{name}' has shape {declared}, expected {shape}")
                a = npz[name]
            except ConvertError:
                raise
            except ValueError as e:  # object arrays need pickle, which is refused
                raise ConvertError(f"{path}: key '{name}' is not plain numeric data ({e})")
            except Exception as e:  # zipfile and numpy raise many kinds on a damaged member
                raise ConvertError(f"{path}: key '{name}' is corrupt ({type(e).__name__}: {e})")
            if a.shape != shape:
                raise ConvertError(f"{path}: key '{name}' has shape {a.shape}, expected {shape}")
            if is_bool:
                if not (a.dtype == np.bool_ or np.issubdtype(a.dtype, np.integer)) or not np.isin(a, (0, 1)).all():
                    raise ConvertError(f"{path}: key '{name}' must hold booleans (dtype {a.dtype})")
                sample[name] = a.astype(np.uint8)
            else:
                if not (np.issubdtype(a.dtype, np.floating) or np.issubdtype(a.dtype, np.integer)):
                    raise ConvertError(f"{path}: key '{name}' has dtype {a.dtype}, expected numbers")
                a = a.astype(np.float32)
                if not np.isfinite(a).all():
                    raise ConvertError(f"{path}: key '{name}' has NaN or Inf values")
                sample[name] = a
        if "map_name" in npz.files and "token" in npz.files:
            try:
                sample_id = f"{text_of(npz['map_name'])}_{text_of(npz['token'])}"
            except (ValueError, IndexError):
                raise ConvertError(f"{path}: key 'map_name'/'token' is not plain text")
            except Exception as e:  # a damaged member, as above
                raise ConvertError(f"{path}: key 'map_name'/'token' is corrupt ({type(e).__name__}: {e})")
        else:
            sample_id = os.path.splitext(os.path.basename(path))[0]
    return sample, sample_id


class Writer:
    """Appends samples a chunk at a time to resizable, compressed datasets."""

    def __init__(self, f, chunk):
        self.f, self.chunk, self.count, self.pending, self.ids = f, chunk, 0, [], []
        for name, shape, is_bool in KEYS:
            f.create_dataset(name, shape=(0,) + shape, maxshape=(None,) + shape, chunks=(chunk,) + shape,
                             dtype=np.uint8 if is_bool else np.float32, compression="gzip", compression_opts=1,
                             shuffle=True)

    def add(self, sample, sample_id):
        self.pending.append(sample)
        self.ids.append(sample_id)
        if len(self.pending) == self.chunk:
            self.flush()

    def flush(self):
        if not self.pending:
            return
        n = len(self.pending)
        for name, _, _ in KEYS:
            ds = self.f[name]
            ds.resize(self.count + n, axis=0)
            ds[self.count:self.count + n] = np.stack([s[name] for s in self.pending])
        self.count += n
        self.pending = []


def convert(inp, out, scenario_type, chunk):
    files = sorted(glob.glob(os.path.join(inp, "*.npz")))
    if not files:
        raise ConvertError(f"{inp}: no .npz files")
    try:
        from tqdm import tqdm
    except ImportError:
        def tqdm(x, **_):
            return x
    tmp = f"{out}.tmp.{os.getpid()}"
    try:
        with h5py.File(tmp, "w", libver=("v108", "v108")) as f:  # checksummed headers, as util/h5.cpp writes
            w = Writer(f, chunk)
            for path in tqdm(files, desc="npz", unit="sample", file=sys.stderr, disable=None):
                w.add(*read_sample(path))
            w.flush()
            for key, values in (("scenario_id", w.ids), ("scenario_type", [scenario_type] * w.count)):
                data, text = fixed_strings(values)
                f.create_dataset(key, data=data, dtype=text)
            f.create_dataset("frame_index", data=np.zeros(w.count, np.int64), chunks=(min(4096, w.count),),
                             compression="gzip", compression_opts=1, shuffle=True)
            f.attrs["format"] = np.bytes_("tddm.scenes")
            f.attrs["schema_version"] = np.int64(SCHEMA_VERSION)
            f.attrs["num_samples"] = np.int64(w.count)
        os.replace(tmp, out)
        return w.count
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--in", dest="inp", required=True, help="folder of Diffusion Planner .npz samples")
    ap.add_argument("--out", required=True, help="output scene-tensor HDF5 file")
    ap.add_argument("--scenario-type", default="unlabelled", help="scenario type stored for every sample")
    ap.add_argument("--chunk", type=int, default=64, help="samples per HDF5 chunk (64-256)")
    args = ap.parse_args(argv)
    try:
        if h5py is None:
            raise ConvertError("h5py is not installed (pip install h5py)")
        if not 1 <= args.chunk <= 4096:
            raise ConvertError(f"--chunk must be in 1 .. 4096, got {args.chunk}")
        n = convert(args.inp, args.out, args.scenario_type, args.chunk)
        print(f"wrote {n} samples to {args.out}")
    except (ConvertError, OSError) as e:
        print(f"convert_npz.py: error: {e}", file=sys.stderr)
        return 1
    except Exception as e:  # a case the checks above missed: still one line (TDDM_TRACEBACK=1 shows where)
        if os.environ.get("TDDM_TRACEBACK"):
            raise
        print(f"convert_npz.py: error: {args.inp}: {type(e).__name__}: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
