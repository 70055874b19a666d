#!/usr/bin/env bash
# bench/orbit.sh [OUT]: a camera orbit, simulated for every policy.
# For each scene (default lobster and mri_head), one cost profile per view of a 36-view orbit
# (azimuth 0, 10, ..., 350 degrees at the scene's elevation; `parzsweep profile`, one pass over
# each calibration grid, each on a pinned core of its own, two at a time where there are two).
# Then `parzsweep simulate` plays the 36 profiles in order on one policy object per policy and
# worker count (16 and 64), twice round (the second lap is recorded, so that the first view too
# has a previous frame), at 16x16, 32x32 and 40x40 tiles (TILINGS); and previous-frame once more
# with every view played twice in a row (OUT/SCENE/TILES-exact), its history then the view's
# own costs. Each frame's makespan against its bound (the tiles' modelled work / P) lands in
# OUT/SCENE/TILES/frames.jsonl; bench/thesis.py turns them into docs/thesis.md's orbit section.
# OUT defaults to build/thesis/orbit; profiles already there are reused (an interrupted run
# resumes). About 8 minutes on the project's 2-core machine: 4 profiling, 4 simulating.
#   SCENES="lobster" VIEWS=12 TILINGS=32x32 bench/orbit.sh     (a quick look)
set -euo pipefail
# a bench measures the cost model's error: it simulates on every profile and reports it
export PARZSWEEP_ACCEPT_MODEL_ERROR=1
cd "$(dirname "$0")/.."
out=${1:-build/thesis/orbit}
scenes=${SCENES:-lobster mri_head}
views=${VIEWS:-36}
tilings=${TILINGS:-16x16 32x32 40x40}
bin=build/default/apps/parzsweep
[ -f build/default/build.ninja ] || cmake --preset default >/dev/null
cmake --build --preset default --target parzsweep
# views are profiled JOBS at a time (default: one per core, at most 2), each pinned to a core
# of its own, cores PIN_CPU, PIN_CPU+1, ...; the views of one orbit are compared with each
# other, so what the neighbouring core's job costs through the shared cache is the same for all
jobs=${JOBS:-$(( $(nproc) < 2 ? 1 : 2 ))}
pin_base=${PIN_CPU:-0}
have_taskset=$(command -v taskset >/dev/null && echo 1 || echo 0)
for s in $scenes; do
  scene=../shared/scenes/$s.json
  if [ ! -f "$scene" ]; then echo "orbit: SKIPPED $s: $scene not found" >&2; continue; fi
  mkdir -p "$out/$s"
  profiles=() todo=()
  for ((v = 0; v < views; ++v)); do
    az=$((v * 360 / views))
    p="$out/$s/az$az.profile.json"
    [ -f "$p" ] || todo+=("$az")
    profiles+=(--profile "$p")
  done
  for ((i = 0; i < ${#todo[@]}; i += jobs)); do
    pids=()
    for ((j = 0; j < jobs && i + j < ${#todo[@]}; ++j)); do
      az=${todo[i + j]}
      echo "orbit: $s: profiling view $((i + j + 1))/${#todo[@]} (azimuth $az)" >&2
      pin=()
      [ "$have_taskset" = 1 ] && pin=(taskset -c $((pin_base + j)))
      "${pin[@]}" "$bin" profile "$scene" --set camera.azimuth=$az --repeat 1 --out "$out/$s/az$az.profile.json" \
        >/dev/null &
      pids+=($!)
    done
    for pid in "${pids[@]}"; do wait "$pid"; done
  done
  # previous-frame given each view's own costs: every view played twice in a row, the second
  # play recorded (odd frames), so that its history is that view's exact costs: what is left
  # of its gap to the bound is the cost of cutting, not the camera's motion
  twice=()
  for p in "${profiles[@]}"; do [ "$p" = --profile ] || twice+=(--profile "$p" --profile "$p"); done
  for t in $tilings; do
    echo "orbit: $s: simulating the orbit at $t tiles, P = 16, 64" >&2
    "$bin" simulate "${profiles[@]}" --frames 2 --threads 16,64 --tiles "$t" --out "$out/$s/$t" >/dev/null
    "$bin" simulate "${twice[@]}" --frames 1 --threads 16,64 --tiles "$t" --policies previous-frame \
      --out "$out/$s/$t-exact" >/dev/null
  done
done
echo "orbit: done; results in $out" >&2
