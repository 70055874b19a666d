#!/usr/bin/env bash
# bench/traversal_balance.sh [OUT]: how the policies' balance differs between the kernel's two
# traversals of the same image (docs/policies.md). Profiles fuel, lobster,
# mri_head and cthead on one core under render.traversal "sweep" and "rays", simulates every
# registered policy on 8x8 tiles at P = 4, 16, 64, 256 on each profile, and prints each
# policy's simulated makespan over its lower bound under both. About 5 minutes here.
set -euo pipefail
# a bench measures the cost model's error: it simulates on every profile and reports it
export PARZSWEEP_ACCEPT_MODEL_ERROR=1
cd "$(dirname "$0")/.."
out=${1:-build/traversal-balance}
if [ ! -d ../shared/scenes ]; then
  echo "traversal_balance: skip: ../shared/scenes not found (the real scenes are needed)" >&2
  exit 0
fi
[ -x build/default/apps/parzsweep ] || { cmake --preset default >/dev/null && cmake --build --preset default; }
bin=build/default/apps/parzsweep
mkdir -p "$out"
for s in fuel lobster mri_head cthead; do
  for t in sweep rays; do
    p="$out/$s-$t.profile.json"
    [ -f "$p" ] || taskset -c 0 "$bin" profile "../shared/scenes/$s.json" --set "render.traversal=\"$t\"" --out "$p" >/dev/null 2>&1
    "$bin" simulate --profile "$p" --policies all --threads 4,16,64,256 --tiles 8x8 --out "$out/$s-$t" >/dev/null
  done
done
/usr/bin/python3 - "$out" <<'EOF'
import glob, json, os, sys
out = sys.argv[1]
cell = {}
frame = {}
for f in glob.glob(os.path.join(out, "*-*", "*.json")):
    r = json.load(open(f))
    scene, trav = os.path.basename(os.path.dirname(f)).rsplit("-", 1)
    cell[(scene, r["policy"], r["threads"], trav)] = r["makespan_over_lb"]
    if r["threads"] == 4:
        frame[(scene, trav)] = r["work_s"]
policies = sorted({k[1] for k in cell})
print("| scene | P | " + " | ".join(policies) + " |")
print("|---|---|" + "---|" * len(policies))
for scene in ["fuel", "lobster", "mri_head", "cthead"]:
    for P in [4, 16, 64, 256]:
        row = []
        for p in policies:
            a, b = cell.get((scene, p, P, "sweep")), cell.get((scene, p, P, "rays"))
            row.append(f"{a:.2f} / {b:.2f}" if a and b else "-")
        print(f"| {scene} | {P} | " + " | ".join(row) + " |")
print("\ncells: simulated makespan / lower bound, sweep / rays (8x8 tiles)")
for scene in ["fuel", "lobster", "mri_head", "cthead"]:
    if (scene, "sweep") in frame and (scene, "rays") in frame:
        print(f"{scene}: modelled one-worker work, sweep {frame[(scene, 'sweep')] * 1e3:.1f} ms, rays {frame[(scene, 'rays')] * 1e3:.1f} ms")
EOF
