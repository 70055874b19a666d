#!/usr/bin/env bash
# bench/thesis.sh [OUT]: rerun the thesis's experiments and regenerate docs/thesis.md.
# Three sweeps over the four shared scenes (bench/specs/thesis*.json): real runs at P = 1, 2
# (every policy, 1x1..16x16 tiles, 3 repeats), simulated runs at P = 1..1024 (every policy,
# 2x2..64x64) and emulated runs at P = 3, 4 as the simulator's check; a cost profile per
# scene; the 36-view camera orbit (bench/orbit.sh); the kernel's error against time at 512
# pixels (bench/error_time.py --no-vtk); then bench/thesis.py writes the document and its
# charts (docs/thesis/). Results go to OUT (default build/thesis); an interrupted run resumes
# where it stopped. About 18-23 minutes on the project's 2-core machine from a clean clone, the
# builds included (1358 s on 2026-12-16; 1056 s on 2026-12-19 with the builds already there);
# run it with nothing else running, the real runs are timings.
set -euo pipefail
# a bench measures the cost model's error: it simulates on every profile and reports it
export PARZSWEEP_ACCEPT_MODEL_ERROR=1
cd "$(dirname "$0")/.."
out=${1:-build/thesis}
if [ ! -d ../shared/scenes ] || [ ! -d ../shared/data ]; then
  echo "thesis: ../shared/scenes and ../shared/data are needed (the thesis's datasets); not found" >&2
  exit 1
fi
# only the binaries this needs, brought up to date (a stale one would write a stale document)
[ -f build/default/build.ninja ] || cmake --preset default >/dev/null
cmake --build --preset default --target parzsweep
mkdir -p "$out"
for spec in thesis thesis-simulated thesis-emulated; do
  build/default/apps/parzsweep sweep "bench/specs/$spec.json" --out "$out/$spec" --resume
done
# the kernel's cost against points and fragments: one profile per scene, one pinned core
mkdir -p "$out/profiles"
for s in fuel lobster mri_head cthead; do
  p="$out/profiles/$s.profile.json"
  [ -f "$p" ] || taskset -c 0 build/default/apps/parzsweep profile "../shared/scenes/$s.json" --out "$p" >/dev/null
done
# the camera orbit (every policy, previous-frame learning from the frame before)
bench/orbit.sh "$out/orbit"
# error against run time across the kernel's settings (the release-bench build: bench_kernel
# renders the converged references)
[ -f build/release-bench/build.ninja ] || cmake --preset release-bench >/dev/null
cmake --build --preset release-bench --target parzsweep bench_kernel
/usr/bin/python3 bench/error_time.py --sizes 512 --no-vtk --frames 2 --work "$out/error_time" >/dev/null
/usr/bin/python3 bench/thesis.py "$out" docs/thesis.md
