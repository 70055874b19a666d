#!/usr/bin/env bash
# The kernel's pixels do not depend on how it was built (design §3.7, docs/kernel.md §7): two
# parzsweep binaries, for example the default build (-O2, the instruction set PARZ_KERNEL_ISA
# picked) and the sanitizer build configured with -DPARZ_KERNEL_ISA=x86-64 (-O0, the baseline
# instruction set), render the same generated scenes with both traversals, orthographic and
# perspective, linear and sampled segments; every pixel's colour must be bit-identical (the
# images compared with render --reference: 0 differing pixels, max abs 0). CI runs it.
#   build_invariance.sh PARZSWEEP_A PARZSWEEP_B WORKDIR
set -euo pipefail
a=$1
b=$2
work=$3
rm -rf "$work" && mkdir -p "$work"
cat > "$work/blobs.json" <<'JSON'
{ "volume": {"generator": "blobs", "size": [56, 48, 40],
             "blobs": [{"centre": [0.3, 0.4, 0.5], "sigma": 0.15, "amplitude": 1.0},
                       {"centre": [0.7, 0.6, 0.4], "sigma": 0.1, "amplitude": 0.8}]},
  "transfer_function": {"color": [[0, 0.2, 0.3, 1.0], [0.5, 1.0, 0.6, 0.2], [1.0, 1.0, 1.0, 1.0]],
                        "opacity": [[0.1, 0], [0.4, 0.3], [1.0, 0.9]]},
  "camera": {"projection": "orthographic", "azimuth": 33, "elevation": 21},
  "image": {"width": 120, "height": 96},
  "render": {"early_termination": 0.0001, "skip_empty": true} }
JSON
cat > "$work/ml.json" <<'JSON'
{ "volume": {"generator": "marschner-lobb", "size": [33, 33, 33]},
  "transfer_function": {"preset": "threshold", "threshold": 0.3, "max_opacity": 0.8},
  "camera": {"projection": "perspective", "azimuth": 120, "elevation": -35, "view_angle": 40},
  "image": {"width": 96, "height": 96},
  "render": {"early_termination": 0, "skip_empty": false} }
JSON
cases=0
for scene in blobs ml; do
  for traversal in sweep rays; do
    for samples in 1 3; do
      name="$scene-$traversal-$samples"
      sets=(--set "render.traversal=\"$traversal\"" --set "render.segment_samples=$samples")
      "$a" render "$work/$scene.json" --threads 2 --no-check "${sets[@]}" --out "$work/$name.a.exr" >/dev/null
      "$b" render "$work/$scene.json" --threads 2 --no-check "${sets[@]}" --reference "$work/$name.a.exr" \
        --report "$work/$name.json" > "$work/$name.log"
      python3 - "$work/$name.json" "$name" <<'PY'
import json, sys
e = json.load(open(sys.argv[1])).get("error_vs_reference")
if not e or e["differing_pixels"] != 0 or e["max_abs"] != 0:
    sys.exit(f"FAIL {sys.argv[2]}: the two builds' images differ: {e}")
PY
      cases=$((cases + 1))
    done
  done
done
echo "build invariance: $cases cases, every pixel bit-identical between $a and $b"
