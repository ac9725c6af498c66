#!/usr/bin/env bash
# The installed C package end to end: install the build into a temporary prefix, build
# examples/plan_c against that prefix only, and plan a generated scene with the shipped model.
#   tests/capi/check_package.sh BUILD_DIR TDDM_BINARY
set -euo pipefail
build=$1 tddm=$2
tmp=$(mktemp -d /tmp/tddm_capi_XXXXXX)
trap 'rm -rf "$tmp"' EXIT
cmake --install "$build" --prefix "$tmp/prefix" > "$tmp/install.log"
test -f "$tmp/prefix/include/tddm/tddm.h"
test -f "$tmp/prefix/lib/cmake/tddm/tddmConfig.cmake"
# Only tddm_* symbols leave the library.
if nm -D --defined-only "$tmp/prefix/lib/libtddm.so" | awk '{print $3}' | grep -v '^tddm_' | grep -v '^$' | grep -qv '^_'; then
  echo "libtddm exports symbols other than tddm_*:"; nm -D --defined-only "$tmp/prefix/lib/libtddm.so" | grep -v ' tddm_' | head; exit 1
fi
cmake -S examples/plan_c -B "$tmp/example" -DCMAKE_PREFIX_PATH="$tmp/prefix" > "$tmp/configure.log"
cmake --build "$tmp/example" > "$tmp/build.log"
"$tddm" generate --out "$tmp/world" --scenarios 3 --seed 5 --jobs 1 > /dev/null 2>&1
out=$("$tmp/example/plan_scene" models/tddm-world "$tmp/world/scenes.h5" 2)
echo "$out"
# The example's plan at 8 s is the engine's (tddm plan prints it to 0.1 m).
want=$("$tddm" plan --model models/tddm-world --scenes "$tmp/world/scenes.h5" --index 2 | sed -n 's/.*plan end (\([-0-9.]*\), \([-0-9.]*\)) m.*/\1 \2/p')
got=$(echo "$out" | awk '$1 == "8.0" {printf "%.1f %.1f", $3, $4}')
[ "$want" = "$got" ] || { echo "plan end: example '$got', tddm plan '$want'"; exit 1; }
# Bad input: a status and the message, exit 1.
if "$tmp/example/plan_scene" /no/such/model "$tmp/world/scenes.h5" 2> "$tmp/err"; then exit 1; fi
grep -q "/no/such/model" "$tmp/err"
echo "installed package: ok"
