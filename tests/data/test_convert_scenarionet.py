#!/usr/bin/env python3
"""Tests of tools/convert_scenarionet.py.

    test_convert_scenarionet.py --tddm BIN --realdata DIR    # the recorded scenes (exit 77 when DIR is absent)
    test_convert_scenarionet.py --tddm BIN --bad-input       # malformed pickles (needs no data)

On the real scenes the checks are computed here by hand from the pickles: ego_agent_future against
the recorded poses moved into the current rear-axle frame, the neighbour slots against the nearest
agents, and every lane tensor against a resampling of its recorded centreline.
"""
import argparse
import os
import pickle
import subprocess
import sys
import tempfile

try:
    import h5py
    import numpy as np
except ImportError:
    sys.exit(77)

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CONVERTER = os.path.join(ROOT, "tools", "convert_scenarionet.py")
DYNAMIC = {"VEHICLE": 0, "PEDESTRIAN": 1, "CYCLIST": 2}


def check(cond, msg):
    if not cond:
        print(f"FAIL: {msg}", file=sys.stderr)
        sys.exit(1)


def run_converter(inp, out, tddm):
    return subprocess.run([sys.executable, CONVERTER, "--in", inp, "--out", out, "--tddm", tddm],
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


def to_frame(points, x, y, h):
    c, s = np.cos(h), np.sin(h)
    d = np.asarray(points, dtype=np.float64) - [x, y]
    return np.stack([c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1]], axis=-1)


def rear_axle(scene):
    """The ego's rear-axle poses: nuScenes records them; Waymo records the box centre, which lies
    L/2 - 0.2177 L ahead of the rear axle (the converter's documented geometry)."""
    st = scene["tracks"][scene["metadata"]["sdc_id"]]["state"]
    pos, h = np.asarray(st["position"], dtype=np.float64)[:, :2], np.asarray(st["heading"], dtype=np.float64)
    if scene["metadata"]["dataset"] != "nuscenes":
        length = max(np.max(np.asarray(st["length"])), np.max(np.asarray(st["width"])))
        pos = pos - (0.5 - 0.2177) * length * np.stack([np.cos(h), np.sin(h)], axis=1)
    return pos, h


def check_future(scene, out, rows):
    pos, h = rear_axle(scene)
    for r in rows:
        f = int(out["frame_index"][r])
        local = to_frame(pos[f + 1:f + 81], pos[f, 0], pos[f, 1], h[f])
        got = out["ego_agent_future"][r]
        check(np.abs(got[:, :2] - local).max() < 2e-3, f"{scene['id']} frame {f}: ego_agent_future positions")
        check(np.abs(wrap(got[:, 2] - (h[f + 1:f + 81] - h[f]))).max() < 1e-4, f"{scene['id']} frame {f}: future headings")


def check_kinematics(scene, out, rows):
    """The ego's vx, vy, ax, ay at frame f: the value and slope at f of a least-squares line through
    the recorded world velocities of frames f - 10 .. f, in the body frame (np.polyfit here, the
    converter's own fit there); no later frame may change them. (The scene's yaw rate and steering
    are the feature builder's, from the heading's last step, as for generated scenes.)"""
    st = scene["tracks"][scene["metadata"]["sdc_id"]]["state"]
    vel = np.asarray(st["velocity"], dtype=np.float64)[:, :2]
    head = np.asarray(st["heading"], dtype=np.float64)
    for r in rows:
        f = int(out["frame_index"][r])
        t = (np.arange(f - 10, f + 1) - f) * 0.1
        (bx, cx), (by, cy) = np.polyfit(t, vel[f - 10:f + 1, 0], 1), np.polyfit(t, vel[f - 10:f + 1, 1], 1)
        c, s = np.cos(head[f]), np.sin(head[f])
        want = [c * cx + s * cy, -s * cx + c * cy, c * bx + s * by, -s * bx + c * by]
        got = out["ego_current_state"][r][4:8]
        check(np.abs(got - want).max() < 1e-3, f"{scene['id']} frame {f}: ego kinematics {got} against {np.round(want, 4)}")


def expected_neighbours(scene, f, x, y, h):
    sdc = scene["metadata"]["sdc_id"]
    cands = []
    for key, t in scene["tracks"].items():
        st = t["state"]
        if key == sdc or t["type"] not in DYNAMIC or not bool(np.asarray(st["valid"]).reshape(-1)[f]):
            continue
        p = to_frame(np.asarray(st["position"], dtype=np.float64)[f, :2], x, y, h)
        cands.append((float(np.hypot(*p)), t["type"] != "VEHICLE", p))
    cands.sort(key=lambda c: c[0])
    if len(cands) > 32:  # Diffusion Planner's cap: at most 10 pedestrians + bicycles unless slots are free
        vru = [c for c in cands if c[1]]
        chosen = [c for c in cands if not c[1]] + vru[:10]
        chosen += vru[10:10 + max(0, 32 - len(chosen))]
        cands = sorted(chosen, key=lambda c: c[0])[:32]
    return cands


def check_neighbours(scene, out, rows):
    pos, h = rear_axle(scene)
    for r in rows:
        f = int(out["frame_index"][r])
        want = expected_neighbours(scene, f, pos[f, 0], pos[f, 1], h[f])
        now = out["neighbor_agents_past"][r][:, -1, :]
        filled = int((np.abs(now).sum(axis=1) > 0).sum())
        check(filled == len(want), f"{scene['id']} frame {f}: {filled} neighbour slots filled, expected {len(want)}")
        for slot, (dist, _, p) in enumerate(want):
            check(np.abs(now[slot, :2] - p).max() < 2e-3, f"{scene['id']} frame {f}: slot {slot} is not the agent {dist:.2f} m away")
        dists = np.hypot(now[:filled, 0], now[:filled, 1])
        check(np.all(np.diff(dists) >= -1e-4), f"{scene['id']} frame {f}: neighbour slots not nearest first")


def centrelines(scene):
    lines = []
    for f in scene["map_features"].values():
        if isinstance(f, dict) and str(f.get("type", "")).startswith("LANE_") and f["type"] != "LANE_BIKE_LANE":
            line = np.asarray(f["polyline"], dtype=np.float64)[:, :2]
            keep = np.r_[True, np.linalg.norm(np.diff(line, axis=0), axis=1) > 1e-6]
            if keep.sum() >= 2:
                lines.append(line[keep])
    return lines


def arc_position(line, p):
    """Arc length of the foot of p on the polyline, and its distance."""
    a, d = line[:-1], np.diff(line, axis=0)
    seg = np.linalg.norm(d, axis=1)
    t = np.clip(((p - a) * d).sum(axis=1) / np.maximum(seg ** 2, 1e-12), 0, 1)
    dist = np.linalg.norm(a + t[:, None] * d - p, axis=1)
    i = int(dist.argmin())
    return float(np.r_[0, np.cumsum(seg)][i] + t[i] * seg[i]), float(dist[i])


def check_lanes(scene, out, rows):
    pos, h = rear_axle(scene)
    lines = centrelines(scene)
    starts = np.array([l[0] for l in lines])
    ends = np.array([l[-1] for l in lines])
    for r in rows:
        f = int(out["frame_index"][r])
        x, y, hh = pos[f, 0], pos[f, 1], h[f]
        lanes = out["lanes"][r]
        for k in np.nonzero(np.abs(lanes).sum(axis=(1, 2)) > 0)[0][:25]:
            pts = lanes[k, :, :2].astype(np.float64)
            world = np.stack([x + np.cos(hh) * pts[:, 0] - np.sin(hh) * pts[:, 1],
                              y + np.sin(hh) * pts[:, 0] + np.cos(hh) * pts[:, 1]], axis=1)
            match = np.nonzero((np.linalg.norm(starts - world[0], axis=1) < 2e-3) &
                               (np.linalg.norm(ends - world[-1], axis=1) < 2e-3))[0]
            check(len(match) > 0, f"{scene['id']} frame {f}: lane slot {k} does not start and end on a recorded lane")
            line = lines[match[0]]
            length = float(np.linalg.norm(np.diff(line, axis=0), axis=1).sum())
            for i in range(20):
                s, dist = arc_position(line, world[i])
                check(dist < 2e-3 and abs(s - length * i / 19) < 2e-3 + 1e-4 * length,
                      f"{scene['id']} frame {f}: lane slot {k} point {i} is not at {i}/19 of the centreline")
            step = lanes[k, :-1, 2:4]
            check(np.abs(step - np.diff(pts, axis=0)).max() < 1e-3, f"{scene['id']}: lane slot {k}: dx, dy are not the steps")
            check(np.all(lanes[k, -1, 2:4] == 0), f"{scene['id']}: lane slot {k}: the last point's dx, dy must be 0")


def check_limits(scene, out, rows):
    """nuScenes has no speed limits (its 100 km/h is the format conversion's placeholder): every lane
    is 'unknown'. Waymo's posted limits come through in m/s."""
    has = out["lanes_has_speed_limit"][rows]
    limits = out["lanes_speed_limit"][rows]
    if scene["metadata"]["dataset"] == "nuscenes":
        check(not has.any() and not limits.any(), f"{scene['id']}: nuScenes lanes must carry no speed limit")
    else:
        posted = {round(float(f["speed_limit_kmh"]) / 3.6, 3) for f in scene["map_features"].values()
                  if isinstance(f, dict) and float(f.get("speed_limit_kmh", 0) or 0) > 0}
        seen = {round(float(v), 3) for v in limits[has > 0]}
        check(has.any() and seen <= posted, f"{scene['id']}: limits {sorted(seen)} not among the posted {sorted(posted)}")


def real_scenes(realdata, tddm):
    if not os.path.isdir(realdata):
        print(f"skipped: {realdata} absent")
        return 77
    with tempfile.TemporaryDirectory() as tmp:
        run = run_converter(realdata, tmp, tddm)
        check(run.returncode == 0, f"converter failed: {run.stderr.strip().splitlines()[-1:]}")
        with h5py.File(os.path.join(tmp, "scenes.h5"), "r") as out:
            ids = out["scenario_id"].asstr()[:]
            frames = out["frame_index"][:]
            check(out["lanes"].chunks[0] == 64 and out["lanes"].dtype == np.float32, "scenes.h5 chunks / dtype")
            for name in sorted(os.listdir(realdata)):
                if not name.endswith(".pkl"):
                    continue
                with open(os.path.join(realdata, name), "rb") as fh:
                    scene = pickle.load(fh)
                rows = np.nonzero([str(scene["id"]) in i for i in ids])[0]
                T = int(scene["length"])
                check(list(frames[rows]) == list(range(20, T - 80)), f"{scene['id']}: frames {frames[rows][:3]}..., expected 20 .. {T - 81}")
                picks = rows[[0, len(rows) // 2, len(rows) - 1]]
                check_future(scene, out, picks)
                check_kinematics(scene, out, picks)
                check_neighbours(scene, out, picks)
                check_lanes(scene, out, picks[:2])
                check_limits(scene, out, rows)
                print(f"ok: {scene['id']}: {len(rows)} samples")
    return 0


def bad_input(tddm):
    class Evil:
        def __reduce__(self):
            return (os.system, ("echo should-never-run",))

    def declared_array(shape, dtype, data):
        # An ndarray's pickle as numpy writes it, with a state that declares `shape`.
        class Declared:
            def __reduce__(self):
                return (np.ndarray.__reduce__(np.zeros(1))[0], (np.ndarray, (0,), b"b"),
                        (1, shape, np.dtype(dtype), False, data))
        return Declared()

    class DamagedDtype:  # numpy's dtype __setstate__ dereferenced a field of this 6-tuple (SIGSEGV)
        def __reduce__(self):
            return (np.dtype, ("f8", False, True), (3, "<", None, -1, -1, 0))

    T = 200
    ego = {"type": "VEHICLE", "state": {"position": np.zeros((T, 3)), "heading": np.zeros(T),
                                        "velocity": np.ones((T, 2)), "length": np.full((T, 1), 4.5),
                                        "width": np.full((T, 1), 1.9), "valid": np.ones(T, bool)}}
    cases = {
        "list.pkl": (pickle.dumps([1, 2, 3]), "top level is list"),
        # 10^11 float64 declared, 8 bytes given: refused before numpy allocates 800 GB
        "huge_array.pkl": (pickle.dumps({"id": declared_array((10**11,), "float64", b"\0" * 8)}),
                           "declaring shape (100000000000,) of float64 with 8 bytes"),
        # object arrays: numpy would fill the declared shape with None before any check
        "object_array.pkl": (pickle.dumps({"id": declared_array((10**9,), "O", [])}), "refuses ndarray of dtype object"),
        "empty_map.pkl": (pickle.dumps({"id": "x", "length": T, "metadata": {"dataset": "nuscenes", "sdc_id": "ego"},
                                        "tracks": {"ego": ego}, "map_features": {}, "dynamic_map_states": {}}),
                          "key 'map_features' holds no lanes"),
        "evil.pkl": (pickle.dumps({"id": Evil()}), "refuses to load"),
        "dtype_state.pkl": (pickle.dumps({"id": DamagedDtype()}), "a dtype with the state (3, '<', None, -1, -1, 0)"),
        "truncated.pkl": (pickle.dumps({"id": "x", "length": 3, "tracks": {}})[:-5], "not a ScenarioNet scene pickle"),
        "no_tracks.pkl": (pickle.dumps({"id": "x", "length": 200, "metadata": {}, "map_features": {},
                                        "dynamic_map_states": {}}), "key 'tracks' missing"),
        "no_sdc.pkl": (pickle.dumps({"id": "x", "length": 200, "metadata": {"dataset": "waymo", "sdc_id": "7"}, "tracks": {},
                                     "map_features": {}, "dynamic_map_states": {}}), "key 'tracks/7'"),
    }
    for name, (blob, expected) in cases.items():
        with tempfile.TemporaryDirectory() as tmp:
            inp, out = os.path.join(tmp, "in"), os.path.join(tmp, "out")
            os.makedirs(inp)
            with open(os.path.join(inp, name), "wb") as fh:
                fh.write(blob)
            run = run_converter(inp, out, tddm)
            lines = run.stderr.strip().splitlines()
            check(run.returncode == 1, f"{name}: exit code {run.returncode}")
            check(len(lines) == 1 and name in lines[0] and expected in lines[0], f"{name}: error line {lines}")
            check(not os.path.exists(os.path.join(out, "scenarios.h5")), f"{name}: left a scenarios.h5 behind")
            check("should-never-run" not in run.stdout, f"{name}: the pickle ran code")
            print(f"ok: {name}: {lines[0]}")
    return 0


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--tddm", required=True)
    ap.add_argument("--realdata", default=os.path.join(ROOT, "..", "shared", "realdata", "scenarionet"))
    ap.add_argument("--bad-input", action="store_true")
    args = ap.parse_args()
    return bad_input(args.tddm) if args.bad_input else real_scenes(args.realdata, args.tddm)


if __name__ == "__main__":
    sys.exit(main())
