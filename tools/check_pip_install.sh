#!/usr/bin/env bash
# `pip install .` from the repository root into a fresh venv, then plan a generated scene with the
# shipped model from Python (issue 18). System packages first: tools/setup.sh. Takes a few minutes
# (the engine's libraries are built for the module). Usage: tools/check_pip_install.sh [TDDM_BINARY]
set -euo pipefail
cd "$(dirname "$0")/.."
tddm=${1:-build/tddm}
tmp=$(mktemp -d /tmp/tddm_pip_XXXXXX)
trap 'rm -rf "$tmp"' EXIT
/usr/bin/python3 -m venv "$tmp/venv"
"$tmp/venv/bin/pip" install --quiet --disable-pip-version-check . 2>&1 | tail -20
"$tddm" generate --out "$tmp/world" --scenarios 2 --seed 9 --jobs 1 > /dev/null 2>&1
cd "$tmp"  # away from the source tree: the installed package, not python/tddm
"$tmp/venv/bin/python" - "$OLDPWD/models/tddm-world" "$tmp/world/scenes.h5" <<'PY'
import sys
import tddm
planner = tddm.Planner(sys.argv[1])
scene = tddm.open_scenes(sys.argv[2])[1]
r = planner.plan(scene)
print("tddm from %s: plan at 8 s (%.2f, %.2f) m, kept anchor %s" % (tddm.__file__, r["poses"][79, 0], r["poses"][79, 1], r["kept_anchor"]))
assert "site-packages" in tddm.__file__
PY
echo "pip install: ok"
