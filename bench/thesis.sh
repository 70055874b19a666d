#!/usr/bin/env bash
# bench/thesis.sh [OUT]: rerun the thesis's experiments and regenerate docs/thesis.md.
# Three sweeps over the four shared scenes (bench/specs/thesis*.json): real runs at P = 1, 2
# (every policy, 1x1..16x16 tiles, 3 repeats), simulated runs at P = 1..1024 (every policy,
# 2x2..64x64) and emulated runs at P = 3, 4 as the simulator's check; then bench/thesis.py
# writes the document. Results go to OUT (default build/thesis); an interrupted run resumes
# where it stopped. About 8 minutes on the project's 2-core machine; run it with nothing else
# running, the real runs are timings.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-build/thesis}
if [ ! -d ../shared/scenes ] || [ ! -d ../shared/data ]; then
  echo "thesis: ../shared/scenes and ../shared/data are needed (the thesis's datasets); not found" >&2
  exit 1
fi
[ -x build/default/apps/parzsweep ] || { cmake --preset default >/dev/null && cmake --build --preset default; }
mkdir -p "$out"
for spec in thesis thesis-simulated thesis-emulated; do
  build/default/apps/parzsweep sweep "bench/specs/$spec.json" --out "$out/$spec" --resume
done
/usr/bin/python3 bench/thesis.py "$out" docs/thesis.md
