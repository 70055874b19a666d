#!/usr/bin/env bash
# The simulator against real runs on a machine with more cores (docs/simulator.md, "On a
# bigger machine"): one prepared script for the device machine some sessions are lent (16
# cores), to run whenever a session has one, within 8 minutes there.
#
#   bench/device_validate.sh [OUT]        (default out/device-validate)
#
# 1. builds the release preset's CLI (or uses $PARZSWEEP);
# 2. for each scene, measures its cost profile on one pinned core, then renders it for real
#    under every policy at THREADS (default 1 2 4 8 16) x TILES (default 8x8 16x16), REPEAT
#    (default 3) times each: a sweep in real mode;
# 3. simulates the same cases on that profile: a sweep in simulated mode with the scene's
#    "profile" given, so both sides price the same frame;
# 4. prints the error table (bench/device_table.py): per policy and P, the simulated makespan
#    against the median of the real ones, over the scenes and tilings, and writes every case
#    as a JSON line to OUT/device_validation.jsonl.
#
# Scenes: SCENES (default "fuel lobster mri_head cthead") from SCENES_DIR (default
# ../shared/scenes). The device gets a copy of the working tree only: bring the data along in
# an ignored folder, e.g. `mkdir -p .device && cp -r ../shared/scenes ../shared/data .device/`
# and run with SCENES_DIR=.device/scenes, carrying ".device" (about 36 MB for these four).
# A scene file that is absent is skipped with a SKIPPED line. Any scene file works:
# SCENES_DIR=dir SCENES="a b" reads dir/a.json and dir/b.json.
set -euo pipefail
# a bench measures the cost model's error: it simulates on every profile and reports it
export PARZSWEEP_ACCEPT_MODEL_ERROR=1
cd "$(dirname "$0")/.."
out=${1:-out/device-validate}
scenes_dir=${SCENES_DIR:-../shared/scenes}
scenes=${SCENES:-"fuel lobster mri_head cthead"}
threads=${THREADS:-"1 2 4 8 16"}
tiles=${TILES:-"8x8 16x16"}
repeat=${REPEAT:-3}
start=$(date +%s)
say() { echo "device_validate [$(( $(date +%s) - start )) s]: $*" >&2; }

cli=${PARZSWEEP:-}
if [ -z "$cli" ]; then
  say "building the release preset's CLI"
  cmake --preset release-bench >/dev/null
  cmake --build --preset release-bench -j "$(nproc)" --target parzsweep >/dev/null
  cli=build/release-bench/apps/parzsweep
fi
mkdir -p "$out"
pin=(env)
command -v taskset >/dev/null && pin=(taskset -c 0)
json_list() { python3 -c 'import json, sys; print(json.dumps(sys.argv[1].split()))' "$1"; }
ints_list() { python3 -c 'import json, sys; print(json.dumps([int(x) for x in sys.argv[1].split()]))' "$1"; }
say "$(nproc) cores; $("$cli" --help >/dev/null 2>&1 && echo "$cli")"
found=0
for s in $scenes; do
  f=$scenes_dir/$s.json
  if [ ! -f "$f" ]; then
    echo "SKIPPED: $f not present (SCENES_DIR names where the scene files are)"
    continue
  fi
  found=$((found + 1))
  scene=$(cd "$(dirname "$f")" && pwd)/$(basename "$f")
  say "$s: profile on one pinned core"
  "${pin[@]}" "$cli" profile "$scene" --out "$out/$s.profile.json" >/dev/null 2>"$out/$s.profile.log"
  for mode in real simulated; do
    entry=$(python3 -c 'import json, sys; e = {"file": sys.argv[1]}
if sys.argv[3] == "simulated": e["profile"] = sys.argv[2]
print(json.dumps(e))' "$scene" "$(cd "$out" && pwd)/$s.profile.json" "$mode")
    cat > "$out/$s.$mode.spec.json" <<SPEC
{"scenes": [$entry], "policies": $(json_list "$("$cli" policies 2>/dev/null | grep -E '^[a-z]' | awk '{print $1}' | tr '\n' ' ')"),
 "threads": $(ints_list "$threads"), "tiles": $(json_list "$tiles"), "repeat": $([ $mode = real ] && echo "$repeat" || echo 1),
 "mode": "$mode"}
SPEC
    rm -rf "$out/$s.$mode"
    say "$s: $mode sweep"
    "$cli" sweep "$out/$s.$mode.spec.json" --out "$out/$s.$mode" >/dev/null 2>"$out/$s.$mode.log"
  done
done
[ "$found" -gt 0 ] || { echo "SKIPPED: no scene found in $scenes_dir (nothing validated)"; exit 0; }
say "the error table"
python3 bench/device_table.py "$out" $scenes --device "$(nproc) cores, $(uname -m)" | tee "$out/table.md"
say "done; every case in $out/device_validation.jsonl"
