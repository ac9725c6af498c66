#!/usr/bin/env python3
"""Recorded ScenarioNet scenes -> our scenario format (scenarios.h5) and scene tensors (scenes.h5).

    python3 tools/convert_scenarionet.py --in DIR --out DIR [--tddm build/tddm] [--every 1]

Reads every ScenarioNet scene pickle in DIR (numpy + h5py only; pickles are loaded with an unpickler
that admits numpy arrays and plain containers, nothing else), writes DIR_OUT/scenarios.h5 in the
layout of docs/scenario-format.md, then runs `tddm scenes` (the C++ feature builder) to write
DIR_OUT/scenes.h5: one sample per frame with 2 s of history and 8 s of future.

Conversion rules (the quirks are those of ../shared/realdata/README.md):
- frames are taken as exactly 0.1 s apart (Waymo's spacing varies by +-0.0001 s);
- the ego ("sdc"): nuScenes positions are its rear axle, Waymo's its box centre (moved back to the
  rear axle); its length and width are taken as the larger and smaller recorded size (nuScenes
  swaps them); rear overhang 0.218 L, wheelbase 0.597 L (the Chrysler Pacifica's proportions);
  body-frame velocity, acceleration and yaw rate from a least-squares line through the past second
  of recorded world velocities and headings (value and slope at the current frame; no later frame
  is read): nuScenes' recorded speeds step by up to 1.5 m/s from one frame to the next, and
  accelerations differenced from them do not predict the next second's speed change (r = 0.03 to
  0.34 per scene, against 0.98 on the Waymo scene and 0.93 on generated scenes);
- other tracks: box centres; VEHICLE, PEDESTRIAN, CYCLIST, TRAFFIC_CONE, TRAFFIC_BARRIER mapped to our
  types, anything else a generic object;
- lanes: every LANE_* feature but bike lanes; boundaries from the per-point widths (Waymo) or by
  casting lateral rays to the lane polygon (nuScenes); successors/predecessors from entry/exit lanes,
  else geometrically (end within 1 m of a start, heading within 45 deg); each lane is its own
  roadblock; speed limits from speed_limit_kmh (Waymo; nuScenes' are the conversion's placeholder, so
  unknown); Waymo's traffic lights govern their `lane`;
- drivable area: the lane polygons (neither dataset stores drivable-area polygons);
- route: the lanes the ego's rear axle runs along over the log, in order of first visit;
- scenario id "<dataset>-<scene id>" (e.g. nuscenes-scene-0061), type "unlabelled".
"""
import argparse
import contextlib
import glob
import os
import pickle
import shutil
import subprocess
import sys

import numpy as np

from h5_text import fixed_strings

try:
    import h5py
except ImportError:  # the CLI reports it as one line
    h5py = None

DT = 0.1
LIGHT_GREEN, LIGHT_YELLOW, LIGHT_RED, LIGHT_UNKNOWN = 0, 1, 2, 3
TRACK_TYPES = {"VEHICLE": 0, "PEDESTRIAN": 1, "CYCLIST": 2, "TRAFFIC_BARRIER": 4, "TRAFFIC_CONE": 5}
GENERIC_OBJECT = 6
DEFAULT_HALF_WIDTH = 1.75


class ConvertError(Exception):
    """One line naming the file and the key (whitespace runs, newlines included, become one space: a
    key may be a numpy array's repr, and library messages can span lines)."""

    def __init__(self, message):
        super().__init__(" ".join(str(message).split()))


# ---- reading pickles safely ----

def _check_array_state(state):
    """An ndarray's pickled state, checked before numpy allocates it: plain numbers or booleans only
    (ScenarioNet holds no object arrays, whose declared shape numpy would fill before any check), and
    raw data of exactly the declared size."""
    if not isinstance(state, tuple) or len(state) not in (4, 5):
        raise pickle.UnpicklingError("an ndarray with a malformed state")
    shape, dtype, data = state[-4], state[-3], state[-1]
    if not isinstance(shape, tuple) or not all(isinstance(d, int) and d >= 0 for d in shape):
        raise pickle.UnpicklingError(f"an ndarray with shape {shape!r}")
    if not isinstance(dtype, np.dtype) or dtype.hasobject or dtype.kind not in "biuf":
        raise pickle.UnpicklingError(f"refuses ndarray of dtype {dtype} (numbers and booleans only)")
    count = 1
    for d in shape:
        count *= d
    if not isinstance(data, (bytes, bytearray)) or len(data) != count * dtype.itemsize:
        size = len(data) if isinstance(data, (bytes, bytearray)) else type(data).__name__
        raise pickle.UnpicklingError(f"an ndarray declaring shape {shape} of {dtype} with {size} bytes of data")


def _check_dtype_state(state):
    """A dtype's pickled state as numpy writes it for a plain number type: (3, byte order, None,
    None, None, item size, alignment, flags). numpy's own __setstate__ dereferences a field it did
    not check on other shapes (a 6-tuple crashed the interpreter: tools/fuzz_converters.py found it)."""
    ok = (isinstance(state, tuple) and len(state) == 8 and state[0] == 3 and state[1] in ("<", ">", "|", "=")
          and state[2] is None and state[3] is None and state[4] is None
          and all(type(v) is int for v in state[5:]))
    if not ok:
        raise pickle.UnpicklingError(f"a dtype with the state {str(state)[:80]} (numbers and booleans only)")


class _NumpyOnlyUnpickler(pickle._Unpickler):
    """The pure-Python unpickler, so that an array's state can be checked in BUILD before numpy's
    __setstate__ sees it; classes outside the allow-list are refused by name."""
    ALLOWED = {
        ("numpy.core.multiarray", "_reconstruct"), ("numpy._core.multiarray", "_reconstruct"),
        ("numpy.core.multiarray", "scalar"), ("numpy._core.multiarray", "scalar"),
        ("numpy", "ndarray"), ("numpy", "dtype"), ("collections", "defaultdict"), ("collections", "OrderedDict"),
        ("builtins", "int"), ("builtins", "float"), ("builtins", "str"), ("builtins", "list"), ("builtins", "dict"),
    }

    def find_class(self, module, name):
        if (module, name) not in self.ALLOWED:
            raise pickle.UnpicklingError(f"refuses to load {module}.{name}")
        return super().find_class(module, name)

    def load_build(self):
        if isinstance(self.stack[-2], np.ndarray):
            _check_array_state(self.stack[-1])
        elif isinstance(self.stack[-2], np.dtype):
            _check_dtype_state(self.stack[-1])
        super().load_build()

    dispatch = dict(pickle._Unpickler.dispatch)
    dispatch[pickle.BUILD[0]] = load_build


def load_scene(path):
    try:
        with open(path, "rb") as f:
            scene = _NumpyOnlyUnpickler(f).load()
    except Exception as e:  # truncated, not a pickle, or a pickle of something else
        raise ConvertError(f"{path}: not a ScenarioNet scene pickle ({str(e) or type(e).__name__})")
    if not isinstance(scene, dict):
        raise ConvertError(f"{path}: not a ScenarioNet scene (top level is {type(scene).__name__}, not a dict)")
    for key in ("id", "length", "metadata", "tracks", "map_features", "dynamic_map_states"):
        if key not in scene:
            raise ConvertError(f"{path}: key '{key}' missing")
    return scene


def field(path, obj, key, where):
    if not isinstance(obj, dict) or key not in obj:
        raise ConvertError(f"{path}: key '{where}/{key}' missing")
    return obj[key]


def array(path, obj, key, where, length=None, cols=None):
    """obj[key] as float64 of shape (length,) or (length, cols...), finite where it matters."""
    a = np.asarray(field(path, obj, key, where), dtype=np.float64)
    if cols is None and a.ndim == 2 and a.shape[1] == 1:
        a = a[:, 0]  # nuScenes stores sizes as (T, 1)
    if length is not None and (a.ndim == 0 or a.shape[0] != length):
        raise ConvertError(f"{path}: key '{where}/{key}' has shape {a.shape}, expected {length} rows")
    if cols is not None and (a.ndim != 2 or a.shape[1] < cols):
        raise ConvertError(f"{path}: key '{where}/{key}' has shape {a.shape}, expected (N, {cols})")
    return a


# ---- geometry helpers ----

def dedupe(line):
    keep = np.ones(len(line), dtype=bool)
    keep[1:] = np.linalg.norm(np.diff(line, axis=0), axis=1) > 1e-6
    return line[keep]


def tangents(line):
    d = np.gradient(line, axis=0) if len(line) > 1 else np.array([[1.0, 0.0]])
    n = np.linalg.norm(d, axis=1, keepdims=True)
    return d / np.maximum(n, 1e-9)


def ray_hits(points, dirs, polygon):
    """Distance along each ray (point, dir) to its nearest polygon edge; inf where none."""
    a, b = polygon, np.roll(polygon, -1, axis=0)
    e = b - a  # edges
    px, py = points[:, None, 0], points[:, None, 1]
    dx, dy = dirs[:, None, 0], dirs[:, None, 1]
    denom = dx * e[None, :, 1] - dy * e[None, :, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        wx, wy = a[None, :, 0] - px, a[None, :, 1] - py
        s = (wx * e[None, :, 1] - wy * e[None, :, 0]) / denom
        u = (wx * dy - wy * dx) / denom
    ok = (np.abs(denom) > 1e-12) & (s > 1e-6) & (u >= 0) & (u <= 1)
    s = np.where(ok, s, np.inf)
    return s.min(axis=1)


def boundaries_from_widths(center, widths):
    n = tangents(center) @ np.array([[0.0, 1.0], [-1.0, 0.0]])  # left normals
    w = np.where(widths > 0.05, widths, DEFAULT_HALF_WIDTH)
    return center + n * w[:, :1], center - n * w[:, 1:2]


def boundaries_from_polygon(center, polygon):
    n = tangents(center) @ np.array([[0.0, 1.0], [-1.0, 0.0]])
    left, right = ray_hits(center, n, polygon), ray_hits(center, -n, polygon)
    for side in (left, right):
        good = np.isfinite(side)
        side[~good] = np.median(side[good]) if good.any() else DEFAULT_HALF_WIDTH
    return center + n * left[:, None], center - n * right[:, None]


def points_in_polygon(points, polygon):
    x, y = points[:, 0:1], points[:, 1:2]
    a, b = polygon, np.roll(polygon, -1, axis=0)
    crosses = (a[None, :, 1] > y) != (b[None, :, 1] > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        xi = a[None, :, 0] + (y - a[None, :, 1]) * (b[None, :, 0] - a[None, :, 0]) / (b[None, :, 1] - a[None, :, 1])
    return ((crosses & (x < xi)).sum(axis=1) % 2) == 1


def project(points, line):
    """Distance and tangent heading of each point's nearest foot on the polyline."""
    a, d = line[:-1], np.diff(line, axis=0)
    len2 = np.maximum((d * d).sum(axis=1), 1e-12)
    t = np.clip(((points[:, None, :] - a[None]) * d[None]).sum(axis=2) / len2[None], 0, 1)
    foot = a[None] + t[..., None] * d[None]
    dist = np.linalg.norm(points[:, None, :] - foot, axis=2)
    seg = dist.argmin(axis=1)
    return dist[np.arange(len(points)), seg], np.arctan2(d[seg, 1], d[seg, 0])


def wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


# ---- the ego, tracks and map ----

KINEMATICS_WINDOW = 11  # frames (1 s) behind and including the current one


def causal_line_fit(values):
    """Per frame t, the least-squares line through values[t - W + 1 .. t] (fewer at the start):
    its value and slope (per second) at t. values: (T, C); returns two (T, C) arrays."""
    T = values.shape[0]
    level, slope = np.array(values, dtype=np.float64), np.zeros_like(values, dtype=np.float64)
    for t in range(1, T):
        lo = max(0, t - KINEMATICS_WINDOW + 1)
        x = (np.arange(lo, t + 1) - t) * DT
        xc = x - x.mean()
        b = (xc[:, None] * values[lo:t + 1]).sum(axis=0) / (xc * xc).sum()
        slope[t] = b
        level[t] = values[lo:t + 1].mean(axis=0) + b * (0.0 - x.mean())
    return level, slope


def ego_geometry(length, width):
    to_rear = 0.2177 * length
    return {"length": length, "width": width, "rear_axle_to_center": 0.5 * length - to_rear,
            "rear_axle_to_front": length - to_rear, "rear_axle_to_rear": to_rear, "wheelbase": 0.5968 * length}


def convert_ego(path, scene, sdc, T, dataset):
    st = field(path, scene["tracks"][sdc], "state", f"tracks/{sdc}")
    where = f"tracks/{sdc}/state"
    pos = array(path, st, "position", where, T, 2)[:, :2]
    heading = array(path, st, "heading", where, T)
    vel = array(path, st, "velocity", where, T, 2)[:, :2]
    valid = np.asarray(field(path, st, "valid", where)).astype(bool).reshape(-1)
    if valid.shape[0] != T or not valid.all():
        raise ConvertError(f"{path}: key '{where}/valid': the ego is not observed in every frame")
    sizes = array(path, st, "length", where, T), array(path, st, "width", where, T)
    geo = ego_geometry(float(np.max(np.maximum(*sizes))), float(np.max(np.minimum(*sizes))))
    c, s = np.cos(heading), np.sin(heading)
    if dataset != "nuscenes":  # box centre -> rear axle
        pos = pos - geo["rear_axle_to_center"] * np.stack([c, s], axis=1)
    vel, acc = causal_line_fit(vel)
    vx, vy = c * vel[:, 0] + s * vel[:, 1], -s * vel[:, 0] + c * vel[:, 1]
    ax, ay = c * acc[:, 0] + s * acc[:, 1], -s * acc[:, 0] + c * acc[:, 1]
    yaw_rate = causal_line_fit(np.unwrap(heading)[:, None])[1][:, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        steering = np.where(np.abs(vx) > 0.2, np.arctan(yaw_rate * geo["wheelbase"] / np.abs(vx)), 0.0)
    ego = np.stack([pos[:, 0], pos[:, 1], heading, vx, vy, ax, ay, np.clip(steering, -2 * np.pi / 3, 2 * np.pi / 3),
                    yaw_rate], axis=1)
    if not np.isfinite(ego).all():
        raise ConvertError(f"{path}: key '{where}': non-finite ego values")
    return ego, geo


def convert_tracks(path, scene, sdc, T):
    ids, types, states = [], [], []
    for n, key in enumerate(sorted(k for k in scene["tracks"] if k != sdc)):
        track = scene["tracks"][key]
        where = f"tracks/{key}/state"
        st = field(path, track, "state", f"tracks/{key}")
        valid = np.asarray(field(path, st, "valid", where)).astype(bool).reshape(-1)
        if valid.shape[0] != T:
            raise ConvertError(f"{path}: key '{where}/valid' has {valid.shape[0]} frames, expected {T}")
        cols = [array(path, st, "position", where, T, 2)[:, 0], array(path, st, "position", where, T, 2)[:, 1],
                array(path, st, "heading", where, T), array(path, st, "velocity", where, T, 2)[:, 0],
                array(path, st, "velocity", where, T, 2)[:, 1], array(path, st, "length", where, T),
                array(path, st, "width", where, T)]
        x = np.where(valid[:, None], np.stack(cols, axis=1), 0.0)
        if not np.isfinite(x).all():
            raise ConvertError(f"{path}: key '{where}': non-finite values in observed frames")
        ids.append(n + 1)
        types.append(TRACK_TYPES.get(str(track.get("type", "")), GENERIC_OBJECT))
        states.append((x, valid))
    return ids, types, states


def lane_features(scene):
    lanes = {k: f for k, f in scene["map_features"].items()
             if isinstance(f, dict) and str(f.get("type", "")).startswith("LANE_") and f["type"] != "LANE_BIKE_LANE"}
    return dict(sorted(lanes.items()))


def posted_limit(feature, dataset):
    """A lane's posted limit in m/s, 0 when unknown. nuScenes has no speed limits: the 100 km/h that
    about half of its lanes carry is written by the conversion into the ScenarioNet format, so on
    nuScenes every limit is unknown (../shared/realdata/README.md)."""
    if dataset == "nuscenes":
        return 0.0
    limit = float(feature.get("speed_limit_kmh", 0) or 0) / 3.6
    return limit if np.isfinite(limit) and limit > 0 else 0.0


def convert_lanes(path, scene, dataset):
    lanes, key_to_id = [], {}
    for key, f in lane_features(scene).items():
        where = f"map_features/{key}"
        center = dedupe(array(path, f, "polyline", where, cols=2)[:, :2])
        if len(center) < 2 or not np.isfinite(center).all():
            continue  # a degenerate lane carries no geometry
        if "width" in f and np.asarray(f["width"]).shape == (len(f["polyline"]), 2):
            widths = np.asarray(f["width"], dtype=np.float64)
            keep = np.ones(len(f["polyline"]), dtype=bool)
            keep[1:] = np.linalg.norm(np.diff(np.asarray(f["polyline"], dtype=np.float64)[:, :2], axis=0), axis=1) > 1e-6
            left, right = boundaries_from_widths(center, widths[keep])
            polygon = np.concatenate([left, right[::-1]])
        elif "polygon" in f:
            polygon = dedupe(array(path, f, "polygon", where, cols=2)[:, :2])
            if len(polygon) > 1 and np.allclose(polygon[0], polygon[-1]):
                polygon = polygon[:-1]
            left, right = boundaries_from_polygon(center, polygon)
        else:
            left, right = boundaries_from_widths(center, np.zeros((len(center), 2)))
            polygon = np.concatenate([left, right[::-1]])
        key_to_id[key] = len(lanes) + 1
        lanes.append({"key": key, "id": len(lanes) + 1, "center": center, "left": left, "right": right,
                      "polygon": polygon, "speed_limit": posted_limit(f, dataset),
                      "connector": bool(f.get("interpolating", False)), "light": -1, "feature": f})
    link_lanes(lanes, key_to_id)
    return lanes, key_to_id


def link_lanes(lanes, key_to_id):
    def ids(values):
        return sorted({key_to_id[str(v)] for v in (values or []) if str(v) in key_to_id})

    def first_neighbor(entries):
        for e in entries or []:
            fid = str(e.get("feature_id", "")) if isinstance(e, dict) else str(e)
            if fid in key_to_id:
                return key_to_id[fid]
        return -1

    recorded = any("exit_lanes" in l["feature"] or "entry_lanes" in l["feature"] for l in lanes)
    for l in lanes:
        f = l["feature"]
        l["succ"], l["pred"] = ids(f.get("exit_lanes")), ids(f.get("entry_lanes"))
        l["left_nb"], l["right_nb"] = first_neighbor(f.get("left_neighbor")), first_neighbor(f.get("right_neighbor"))
    if recorded or not lanes:
        return
    # No lane graph (nuScenes): B follows A when A's end meets B's start going the same way.
    ends = np.array([l["center"][-1] for l in lanes])
    starts = np.array([l["center"][0] for l in lanes])
    end_h = np.array([np.arctan2(*(l["center"][-1] - l["center"][-2])[::-1]) for l in lanes])
    start_h = np.array([np.arctan2(*(l["center"][1] - l["center"][0])[::-1]) for l in lanes])
    gap = np.linalg.norm(ends[:, None, :] - starts[None, :, :], axis=2)
    turn = np.abs(wrap(start_h[None, :] - end_h[:, None]))
    follows = (gap < 1.0) & (turn < np.pi / 4) & ~np.eye(len(lanes), dtype=bool)
    for a, b in zip(*np.nonzero(follows)):
        lanes[a]["succ"].append(lanes[b]["id"])
        lanes[b]["pred"].append(lanes[a]["id"])


def stop_line_at(point, lane):
    """A 0.5 m deep rectangle across the lane at `point`."""
    dist, heading = project(point[None], lane["center"])
    d = np.array([np.cos(heading[0]), np.sin(heading[0])])
    n = np.array([-d[1], d[0]])
    half = 0.5 * np.linalg.norm(lane["left"][0] - lane["right"][0])
    return np.array([point - n * half, point + d * 0.5 - n * half, point + d * 0.5 + n * half, point + n * half])


def convert_lights_and_stops(path, scene, lanes, key_to_id, T):
    by_id = {l["id"]: l for l in lanes}
    light_ids, states, stops = [], [], []
    names = {"GO": LIGHT_GREEN, "CAUTION": LIGHT_YELLOW, "STOP": LIGHT_RED}
    for n, (key, light) in enumerate(sorted(scene["dynamic_map_states"].items())):
        where = f"dynamic_map_states/{key}"
        raw = np.asarray(field(path, field(path, light, "state", where), "object_state", where + "/state"), dtype=object)
        if raw.shape != (T,):
            raise ConvertError(f"{path}: key '{where}/state/object_state' has shape {raw.shape}, expected ({T},)")
        code = [next((c for word, c in names.items() if isinstance(s, str) and s.endswith(word)), LIGHT_UNKNOWN) for s in raw]
        light_ids.append(n + 1)
        states.append(code)
        lane_id = key_to_id.get(str(light.get("lane", "")), -1)
        if lane_id > 0:
            by_id[lane_id]["light"] = n + 1
            if "stop_point" in light:
                point = np.asarray(light["stop_point"], dtype=np.float64)[:2]
                stops.append((len(stops) + 1, lane_id, n + 1, stop_line_at(point, by_id[lane_id])))
    for key, f in sorted(scene["map_features"].items()):
        if isinstance(f, dict) and f.get("type") == "STOP_SIGN" and "position" in f:
            point = np.asarray(f["position"], dtype=np.float64)[:2]
            for lane_key in f.get("lane", []) or []:
                lane_id = key_to_id.get(str(lane_key), -1)
                if lane_id > 0:
                    stops.append((len(stops) + 1, lane_id, -1, stop_line_at(point, by_id[lane_id])))
    light_states = np.array(states, dtype=np.uint8).T.reshape(-1) if states else np.zeros(0, np.uint8)
    return light_ids, light_states, stops


def route_from_log(ego, lanes):
    """Lane ids the rear axle runs along (inside the lane polygon, heading within 60 deg), first visits in order.

    Per frame, the lane of least cost (distance to its centreline, + 100 outside its polygon; only
    lanes within 3 m of their bounding box, heading within 60 deg, and inside or within 3 m), the
    lowest index on ties. Lanes are taken one at a time against all frames at once."""
    xy, h = ego[:, :2], ego[:, 2]
    cost = np.full((len(ego), len(lanes)), np.inf)
    for i, lane in enumerate(lanes):
        lo, hi = lane["polygon"].min(axis=0), lane["polygon"].max(axis=0)
        near = np.nonzero((lo[0] - 3 <= xy[:, 0]) & (xy[:, 0] <= hi[0] + 3) &
                          (lo[1] - 3 <= xy[:, 1]) & (xy[:, 1] <= hi[1] + 3))[0]
        if len(near) == 0:
            continue
        dist, heading = project(xy[near], lane["center"])
        inside = points_in_polygon(xy[near], lane["polygon"])
        ok = (np.abs(wrap(h[near] - heading)) <= np.pi / 3) & (inside | (dist < 3.0))
        cost[near[ok], i] = (dist + np.where(inside, 0, 100))[ok]
    route = []
    for row in cost:
        i = int(np.argmin(row))
        if np.isfinite(row[i]) and lanes[i]["id"] not in route:
            route.append(lanes[i]["id"])
    return route


@contextlib.contextmanager
def section(path, key):
    """Content of a shape the checks above do not foresee (a list where a dict belongs, a string where
    a number does: the fuzzer's finds, tools/fuzz_converters.py) still ends in one line naming the
    file and the part of the scene, not in a Python exception."""
    try:
        yield
    except ConvertError:
        raise
    except (TypeError, AttributeError, KeyError, ValueError, IndexError, OverflowError) as e:
        raise ConvertError(f"{path}: key '{key}' is malformed ({type(e).__name__}: {e})") from e


def convert_scene(path):
    scene = load_scene(path)
    with section(path, "metadata"):
        meta = scene["metadata"]
        dataset = str(field(path, meta, "dataset", "metadata"))
        sdc = str(field(path, meta, "sdc_id", "metadata"))
    with section(path, "length"):
        T = int(scene["length"])
    with section(path, "tracks"):
        if sdc not in scene["tracks"]:
            raise ConvertError(f"{path}: key 'tracks/{sdc}' (the ego named by metadata/sdc_id) missing")
    if T < 101:
        raise ConvertError(f"{path}: key 'length': {T} frames, fewer than 2 s of history + 8 s of future")
    with section(path, f"tracks/{sdc}"):
        ego, geo = convert_ego(path, scene, sdc, T, dataset)
    with section(path, "tracks"):
        track_ids, track_types, track_states = convert_tracks(path, scene, sdc, T)
    with section(path, "map_features"):
        lanes, key_to_id = convert_lanes(path, scene, dataset)
    if not lanes:
        raise ConvertError(f"{path}: key 'map_features' holds no lanes (LANE_* features): the route and the lane tensors need them")
    with section(path, "dynamic_map_states"):
        light_ids, light_states, stops = convert_lights_and_stops(path, scene, lanes, key_to_id, T)
    with section(path, "map_features"):
        crosswalks = [dedupe(array(path, f, "polygon", f"map_features/{k}", cols=2)[:, :2])
                      for k, f in sorted(scene["map_features"].items()) if isinstance(f, dict) and f.get("type") == "CROSSWALK"]
    with section(path, "route"):
        route = route_from_log(ego, lanes)
    return {"id": f"{dataset}-{scene['id']}", "type": "unlabelled", "map_name": str(meta.get("map", dataset)),
            "num_frames": T, "sim_start_frame": 20, "sim_num_steps": min(150, T - 21), "ego": ego, "geometry": geo,
            "tracks": (track_ids, track_types, track_states), "lanes": lanes, "light_ids": light_ids,
            "light_states": light_states, "stops": stops, "crosswalks": crosswalks, "route": route}


# ---- writing the scenario file (docs/scenario-format.md; data/scenario_layout.h is the C++ twin) ----

POOLS = [  # name, [(dataset, dtype, row shape[, compressed])], chunk rows
    ("lanes", [("ids", np.int64, (5,)), ("speed_limit", np.float64, ()), ("flags", np.uint8, (2,)),
               ("counts", np.int64, (5,))], 1024),
    ("points", [("xy", np.float64, (2,))], 4096),
    ("lane_links", [("id", np.int64, ())], 2048),
    ("crosswalks", [("id", np.int64, ()), ("count", np.int64, ())], 1024),
    ("stop_lines", [("ids", np.int64, (3,)), ("count", np.int64, ())], 1024),
    ("drivable_areas", [("count", np.int64, ())], 1024),
    ("route", [("roadblock", np.int64, ())], 1024),
    ("lights", [("id", np.int64, ())], 1024),
    ("light_states", [("state", np.uint8, ())], 16384),
    ("tracks", [("id", np.int64, ()), ("type", np.uint8, ()), ("span", np.int64, (2,))], 4096),
    ("track_states", [("xy", np.float64, (2,), False), ("state", np.float32, (5,)), ("valid", np.uint8, ())], 4096),
    ("ego", [("state", np.float64, (9,))], 2048),
]


def scenario_rows(s):
    """Every pool's rows for one scenario, column by column (the order of POOLS)."""
    lanes = s["lanes"]
    points = [p for l in lanes for p in (l["center"], l["left"], l["right"])]
    points += [c for c in s["crosswalks"]] + [st[3] for st in s["stops"]] + [l["polygon"] for l in lanes]
    links = [v for l in lanes for v in l["succ"] + l["pred"]]
    ids, types, states = s["tracks"]
    spans, xy, state, valid = [], [], [], []
    for x, v in states:
        frames = np.nonzero(v)[0]
        first, count = (int(frames[0]), int(frames[-1] - frames[0] + 1)) if len(frames) else (0, 0)
        spans.append((first, count))
        xy.append(x[first:first + count, :2])
        state.append(x[first:first + count, 2:7])
        valid.append(v[first:first + count])
    def arr(values, dtype, shape):
        return np.asarray(values, dtype=dtype).reshape((-1,) + shape)
    return {
        "lanes": [arr([(l["id"], l["id"], l["left_nb"], l["right_nb"], l["light"]) for l in lanes], np.int64, (5,)),
                  arr([l["speed_limit"] for l in lanes], np.float64, ()),
                  arr([(l["connector"], False) for l in lanes], np.uint8, (2,)),
                  arr([(len(l["center"]), len(l["left"]), len(l["right"]), len(l["succ"]), len(l["pred"])) for l in lanes],
                      np.int64, (5,))],
        "points": [np.concatenate(points).astype(np.float64) if points else np.zeros((0, 2))],
        "lane_links": [arr(links, np.int64, ())],
        "crosswalks": [arr(range(1, len(s["crosswalks"]) + 1), np.int64, ()), arr([len(c) for c in s["crosswalks"]], np.int64, ())],
        "stop_lines": [arr([st[:3] for st in s["stops"]], np.int64, (3,)), arr([len(st[3]) for st in s["stops"]], np.int64, ())],
        "drivable_areas": [arr([len(l["polygon"]) for l in lanes], np.int64, ())],
        "route": [arr(s["route"], np.int64, ())],
        "lights": [arr(s["light_ids"], np.int64, ())],
        "light_states": [arr(s["light_states"], np.uint8, ())],
        "tracks": [arr(ids, np.int64, ()), arr(types, np.uint8, ()), arr(spans, np.int64, (2,))],
        "track_states": [np.concatenate(xy) if xy else np.zeros((0, 2)), np.concatenate(state).astype(np.float32) if state
                         else np.zeros((0, 5), np.float32), np.concatenate(valid).astype(np.uint8) if valid else np.zeros(0, np.uint8)],
        "ego": [s["ego"].astype(np.float64)],
    }


def create(group, name, data, chunk_rows, compressed=True):
    kw = {}
    if len(data):
        kw["chunks"] = (min(chunk_rows, len(data)),) + data.shape[1:]
        if compressed:
            kw.update(compression="gzip", compression_opts=1, shuffle=True)
    group.create_dataset(name, data=data, **kw)


def write_scenarios(path, scenarios):
    tmp = f"{path}.tmp.{os.getpid()}"
    try:
        with h5py.File(tmp, "w", libver=("v108", "v108")) as f:  # checksummed headers, as util/h5.cpp writes
            rows = [scenario_rows(s) for s in scenarios]
            index = f.create_group("index")
            for name, cols, chunk in POOLS:
                g = f.create_group(name)
                sizes = [len(r[name][0]) for r in rows]
                ends = np.cumsum(sizes)
                create(index, name, np.stack([ends - sizes, ends], axis=1).astype(np.int64).reshape(-1, 2), 1024)
                for c, (col, dtype, shape, *compressed) in enumerate(cols):
                    parts = [r[name][c].astype(dtype).reshape((-1,) + shape) for r in rows]
                    create(g, col, np.concatenate(parts) if parts else np.zeros((0,) + shape, dtype), chunk,
                           compressed[0] if compressed else True)
            sc = f.create_group("scenarios")
            for key in ("id", "type", "map_name"):
                data, text = fixed_strings([s[key] for s in scenarios])
                sc.create_dataset(key, data=data, dtype=text)
            sc.create_dataset("frames", data=np.array([(s["num_frames"], s["sim_start_frame"], s["sim_num_steps"])
                                                       for s in scenarios], dtype=np.int64).reshape(-1, 3))
            sc.create_dataset("dt", data=np.full(len(scenarios), DT))
            sc.create_dataset("seed", data=np.zeros(len(scenarios), dtype=np.uint64))
            geo_keys = ("length", "width", "rear_axle_to_center", "rear_axle_to_front", "rear_axle_to_rear", "wheelbase")
            sc.create_dataset("ego_geometry", data=np.array([[s["geometry"][k] for k in geo_keys] for s in scenarios],
                                                            dtype=np.float64).reshape(-1, 6))
            f.attrs["format"] = np.bytes_("tddm.scenarios")
            f.attrs["schema_version"] = np.int64(1)
            f.attrs["num_scenarios"] = np.int64(len(scenarios))
            f.attrs["world_version"] = np.bytes_("recorded")  # not generated: no world version applies
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


# ---- command line ----

def default_tddm():
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    for candidate in [os.environ.get("TDDM_BIN", "")] + sorted(glob.glob(os.path.join(root, "build*", "tddm"))):
        if candidate and os.access(candidate, os.X_OK):
            return candidate
    return shutil.which("tddm") or "tddm"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--in", dest="inp", required=True, help="folder of ScenarioNet scene pickles")
    ap.add_argument("--out", required=True, help="output folder (scenarios.h5, scenes.h5)")
    ap.add_argument("--tddm", default=None, help="the tddm binary (default: $TDDM_BIN, then build*/tddm)")
    ap.add_argument("--every", type=int, default=1, help="one sample every K frames")
    ap.add_argument("--no-scenes", action="store_true", help="write scenarios.h5 only")
    args = ap.parse_args(argv)
    try:
        if h5py is None:
            raise ConvertError("h5py is not installed (pip install h5py)")
        files = sorted(glob.glob(os.path.join(args.inp, "*.pkl")))
        if not files:
            raise ConvertError(f"{args.inp}: no .pkl scenes")
        try:
            from tqdm import tqdm
        except ImportError:
            def tqdm(x, **_):
                return x
        # disable=None: a bar on terminals only, so logs and errors stay one line each
        scenarios = [convert_scene(p) for p in tqdm(files, desc="scenes", unit="scene", file=sys.stderr, disable=None)]
        os.makedirs(args.out, exist_ok=True)
        scen_path, scenes_path = os.path.join(args.out, "scenarios.h5"), os.path.join(args.out, "scenes.h5")
        write_scenarios(scen_path, scenarios)
        print(f"wrote {len(scenarios)} scenarios to {scen_path}")
        if not args.no_scenes:
            tddm = args.tddm or default_tddm()
            run = subprocess.run([tddm, "scenes", "--scenarios", scen_path, "--out", scenes_path, "--every", str(args.every)],
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            if run.returncode != 0:
                lines = [l for l in run.stderr.strip().splitlines() if l.strip()]
                raise ConvertError(lines[-1] if lines else f"{tddm} scenes failed with exit code {run.returncode}")
            print(run.stdout.strip())
    except (ConvertError, OSError) as e:
        print(f"convert_scenarionet.py: error: {e}", file=sys.stderr)
        return 1
    except Exception as e:  # a case the checks above missed: still one line (TDDM_TRACEBACK=1 shows where)
        if os.environ.get("TDDM_TRACEBACK"):
            raise
        print(f"convert_scenarionet.py: error: {args.inp}: {type(e).__name__}: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
