#!/usr/bin/env python3
"""PyTorch round trip (issue: export): a tiny model trained and exported by the C++ CLI, one sample
planned with a call-by-call trace, replayed by tools/load_in_pytorch.py with the same noise and kept
anchors: trajectories must match to 1e-4. Skips (77) without PyTorch."""
import os
import subprocess
import sys
import tempfile

try:
    import torch  # noqa: F401
except ImportError:
    print("skipping: PyTorch not installed (tools/setup.sh --torch)")
    sys.exit(77)

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def run(*cmd):
    subprocess.run(list(cmd), check=True, cwd=ROOT, stdout=subprocess.DEVNULL)


def main():
    tddm = sys.argv[1]
    tmp = tempfile.mkdtemp(prefix="tddm_roundtrip_")
    world, run_dir, model = os.path.join(tmp, "world"), os.path.join(tmp, "run"), os.path.join(tmp, "model")
    run(tddm, "generate", "--out", world, "--scenarios", "14", "--seed", "3", "--jobs", "2")
    scenes = os.path.join(world, "scenes.h5")
    run(tddm, "train", "--config", "configs/train/tiny.json", "--out", run_dir, "steps=20", 'data.train=["%s"]' % scenes,
        "data.generate.val_scenarios=0", "log.val_every=20", "log.every=10", "data.val_samples=16", "log.progress=false")
    run(tddm, "export", "--run", run_dir, "--out", model)
    trace = os.path.join(tmp, "trace.h5")
    run(tddm, "plan", "--model", model, "--scenes", scenes, "--index", "5", "--trace", trace)
    sys.exit(subprocess.run([sys.executable, os.path.join(ROOT, "tools", "load_in_pytorch.py"), model, "--trace", trace]).returncode)


if __name__ == "__main__":
    main()
