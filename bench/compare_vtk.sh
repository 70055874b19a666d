#!/usr/bin/env bash
# Side by side with VTK's CPU ray caster (../shared/peers/vtk_render.py) on the shared scene
# files: same scene, image size and threads, one right after the other. Prints JSON lines:
# each side's median frame time, the ratio vtk/parzsweep, and, with --error, both images'
# RMSE against parzsweep's converged reference (8-bit PNGs, the same quantisation for both).
# --vtk-sample-distances "0 0.5 0.25" adds a VTK row per ray sample distance (world units; 0
# is VTK's default): finer sampling lowers VTK's error and costs it time, so the rows show
# what VTK needs to reach parzsweep's error.
# Needs: the release-bench build, and the peer's packages (see ../shared/peers/README.md).
#   bench/compare_vtk.sh [--error] [--size N] [--threads "1 2"] [--frames 5]
#                        [--vtk-sample-distances "0 ..."] [SCENE...]
set -euo pipefail
cd "$(dirname "$0")/.."
size=512 threads="1 2" frames=5 error=0 distances=0 scenes=()
while [ $# -gt 0 ]; do
  case "$1" in
    --size) size=$2; shift 2 ;;
    --threads) threads=$2; shift 2 ;;
    --frames) frames=$2; shift 2 ;;
    --error) error=1; shift ;;
    --vtk-sample-distances) distances=$2; shift 2 ;;
    -h|--help) sed -n 2,11p "$0"; exit 0 ;;
    -*) echo "compare_vtk: unknown option $1 (see --help)" >&2; exit 2 ;;
    *) scenes+=("$1"); shift ;;
  esac
done
peer=../shared/peers/vtk_render.py
[ -f "$peer" ] || { echo "SKIPPED: $peer not found" >&2; exit 0; }
[ ${#scenes[@]} -gt 0 ] || scenes=(../shared/scenes/fuel.json ../shared/scenes/lobster.json ../shared/scenes/cthead.json ../shared/scenes/mri_head.json)
bin=build/release-bench/apps/parzsweep
kb=build/release-bench/bench/bench_kernel
[ -x "$bin" ] || { echo "build first: cmake --preset release-bench && cmake --build --preset release-bench" >&2; exit 1; }
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
first_t=$(echo $threads | cut -d' ' -f1)
rmse() { "$kb" --compare "$1" "$2" | python3 -c "import json,sys; print(json.load(sys.stdin)['rmse'])"; }
for scene in "${scenes[@]}"; do
  name=$(basename "$scene" .json)
  ref="$out/reference_${name}_${size}.png"
  if [ "$error" = 1 ]; then  # one converged reference per scene, shared by every row
    echo "compare_vtk: $name: converged reference at ${size}x${size} (slow)" >&2
    (cd "$out" && "$OLDPWD/$kb" --case frame --scene "$OLDPWD/$scene" --sizes "$size" --rounds 1 --views default --reference >/dev/null)
  fi
  for t in $threads; do
    "$bin" render "$scene" --threads "$t" --repeat "$frames" --no-check --set image.width="$size" --set image.height="$size" \
      --out "$out/$name-parz.png" --report "$out/$name-parz.json" >/dev/null
    ours=$(python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['frame_s_median'])" "$out/$name-parz.json")
    for sd in $distances; do
      vtk_json=$(xvfb-run -a -s '-screen 0 1280x1024x24' /usr/bin/python3 "$peer" "$scene" --threads "$t" --frames "$frames" \
        --sample-distance "$sd" --set image.width="$size" --set image.height="$size" --out "$out/$name-vtk.png" 2>/dev/null | tail -1)
      vtk=$(echo "$vtk_json" | python3 -c "import json,sys; print(json.load(sys.stdin)['median_s'])")
      used=$(echo "$vtk_json" | python3 -c "import json,sys; print(json.load(sys.stdin)['sample_distance'])")
      line="{\"bench\":\"compare_vtk\",\"scene\":\"$name\",\"size\":$size,\"threads\":$t,\"vtk_sample_distance\":$used,\"parzsweep_s\":$ours,\"vtk_s\":$vtk,\"vtk_over_parzsweep\":$(python3 -c "print(round($vtk/$ours,3))")"
      if [ "$error" = 1 ] && [ "$t" = "$first_t" ]; then
        line="$line,\"parzsweep_rmse_vs_reference\":$(rmse "$out/$name-parz.png" "$ref"),\"vtk_rmse_vs_reference\":$(rmse "$out/$name-vtk.png" "$ref")"
      fi
      echo "$line}"
    done
  done
done
