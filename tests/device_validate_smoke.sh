#!/usr/bin/env bash
# bench/device_validate.sh on a generated scene at P = 1, 2 (seconds): the script a device
# session runs must work when it is needed, so it is run here on every test run.
#   device_validate_smoke.sh PARZSWEEP WORKDIR
set -euo pipefail
cli=$1
work=$2
rm -rf "$work"
mkdir -p "$work/scenes"
echo '{"volume": {"generator": "marschner-lobb", "size": [16, 16, 16]},
 "transfer_function": {"preset": "threshold", "threshold": 0.3, "max_opacity": 0.6},
 "camera": {"azimuth": 30, "elevation": 20}, "image": {"width": 48, "height": 32}}' > "$work/scenes/small.json"
cd "$(dirname "$0")/.."
PARZSWEEP=$cli SCENES_DIR="$work/scenes" SCENES=small THREADS="1 2" TILES="4x4" REPEAT=2 \
  bench/device_validate.sh "$work/out" > "$work/table.txt" 2> "$work/log.txt" || { cat "$work/log.txt"; exit 1; }
cat "$work/table.txt"
policies=$("$cli" policies | grep -cE '^[a-z]')
rows=$(grep -cE '^\| [a-z-]+ \| [0-9]' "$work/table.txt" || true)
[ "$rows" -eq "$policies" ] || { echo "FAIL: $rows table rows for $policies policies"; exit 1; }
cases=$(wc -l < "$work/out/device_validation.jsonl")
[ "$cases" -eq $((policies * 2)) ] || { echo "FAIL: $cases cases, expected $((policies * 2))"; exit 1; }
grep -q "goal (median <= 5%, worst <= 15%)" "$work/table.txt" || { echo "FAIL: no summary line"; exit 1; }
echo "device_validate smoke: $rows policies x 2 P compared"
