#!/usr/bin/env bash
# bench/orbit.sh [OUT]: a camera orbit, simulated for every policy (issue 14).
# For each scene (default lobster and mri_head), one cost profile per view of a 36-view orbit
# (azimuth 0, 10, ..., 350 degrees at the scene's elevation; `parzsweep profile` on one pinned
# core, PIN_CPU (default 0), one pass over each calibration grid). Then `parzsweep simulate`
# plays the 36 profiles in order on one policy object per policy and worker count (16 and 64),
# twice round (the second lap is recorded, so that the first view too has a previous frame),
# at 16x16 and 32x32 tiles. Each frame's makespan against its bound (the tiles' modelled work
# / P) lands in OUT/SCENE/TILESxTILES/frames.jsonl; bench/thesis.py turns them into
# docs/thesis.md's orbit section. OUT defaults to build/thesis/orbit; profiles already there
# are reused (an interrupted run resumes). About 8 minutes on the project's 2-core machine,
# almost all of it profiling.
#   SCENES="lobster" VIEWS=12 bench/orbit.sh     (fewer scenes or views, for a quick look)
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-build/thesis/orbit}
scenes=${SCENES:-lobster mri_head}
views=${VIEWS:-36}
bin=build/default/apps/parzsweep
[ -x "$bin" ] || { cmake --preset default >/dev/null && cmake --build --preset default; }
pin=()
command -v taskset >/dev/null && pin=(taskset -c "${PIN_CPU:-0}")
for s in $scenes; do
  scene=../shared/scenes/$s.json
  if [ ! -f "$scene" ]; then echo "orbit: SKIPPED $s: $scene not found" >&2; continue; fi
  mkdir -p "$out/$s"
  profiles=()
  for ((v = 0; v < views; ++v)); do
    az=$((v * 360 / views))
    p="$out/$s/az$az.profile.json"
    if [ ! -f "$p" ]; then
      echo "orbit: $s: profiling view $((v + 1))/$views (azimuth $az)" >&2
      "${pin[@]}" "$bin" profile "$scene" --set camera.azimuth=$az --repeat 1 --out "$p" >/dev/null
    fi
    profiles+=(--profile "$p")
  done
  for t in 16x16 32x32; do
    echo "orbit: $s: simulating the orbit at $t tiles, P = 16, 64" >&2
    "$bin" simulate "${profiles[@]}" --frames 2 --threads 16,64 --tiles "$t" --out "$out/$s/$t" >/dev/null
  done
done
echo "orbit: done; results in $out" >&2
