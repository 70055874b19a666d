#!/usr/bin/env bash
# bench/band_tuning.sh [OUT]: choose the banded policies' band_rows and min_rows on the real
# scenes (docs/policies.md). Profiles mri_head, lobster and cthead on one core
# (the profile measures that the kernel's bands share their task's shaft), then simulates
# job-sharing and timestamp-resplit at band_rows = min_rows = 1, 2, 4, 8, 16, 32 on 8x8 and
# 16x16 tiles at P = 4, 16, 64, 256, and prints, per scene, tiling and P, each setting's
# simulated makespan against the best of all settings. About 3 minutes here.
set -euo pipefail
# a bench measures the cost model's error: it simulates on every profile and reports it
export PARZSWEEP_ACCEPT_MODEL_ERROR=1
cd "$(dirname "$0")/.."
out=${1:-build/band-tuning}
if [ ! -d ../shared/scenes ]; then
  echo "band_tuning: skip: ../shared/scenes not found (the real scenes are needed)" >&2
  exit 0
fi
[ -x build/default/apps/parzsweep ] || { cmake --preset default >/dev/null && cmake --build --preset default; }
bin=build/default/apps/parzsweep
mkdir -p "$out"
policies=""
for p in job-sharing timestamp-resplit; do
  for r in 1 2 4 8 16 32; do policies="$policies${policies:+,}$p:band_rows=$r,min_rows=$r"; done
done
for s in mri_head lobster cthead; do
  [ -f "$out/$s.profile.json" ] || taskset -c 0 "$bin" profile "../shared/scenes/$s.json" --out "$out/$s.profile.json" >/dev/null
  for t in 8x8 16x16; do
    "$bin" simulate --profile "$out/$s.profile.json" --policies "$policies" --threads 4,16,64,256 --tiles "$t" \
      --out "$out/$s-$t" >/dev/null
  done
done
/usr/bin/python3 - "$out" <<'EOF'
import glob, json, os, sys
out = sys.argv[1]
rows = {}
for f in glob.glob(os.path.join(out, "*-*", "**", "*.json"), recursive=True):
    r = json.load(open(f))
    if r.get("mode") != "simulated":
        continue
    case = os.path.relpath(f, out).split(os.sep)[0]  # SCENE-TILES
    rows.setdefault((case, r["threads"]), []).append((r["policy"] + (":" + r["params"] if r["params"] else ""), r["makespan_s"], r["makespan_over_lb"]))
settings = sorted({p for v in rows.values() for p, _, _ in v})
print("| scene-tiles | P | " + " | ".join(s.replace("band_rows=", "").replace(",min_rows=", "/") for s in settings) + " |")
print("|---|---|" + "---|" * len(settings))
for (case, P) in sorted(rows, key=lambda k: (k[0], k[1])):
    v = {p: m for p, m, _ in rows[(case, P)]}
    best = min(v.values())
    print(f"| {case} | {P} | " + " | ".join(f"{v[s] / best:.3f}" if s in v else "-" for s in settings) + " |")
print("\ncells: simulated makespan / the best setting's at that scene, tiling and P (1.000 = best)")
EOF
