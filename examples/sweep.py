#!/usr/bin/python3
"""Sweep every policy x worker count on a scene in simulation (to 256 workers) and plot
efficiency against P. Usage: python3 examples/sweep.py [SCENE.json] [--out efficiency.png] [--accept-model-error]"""
import argparse

import matplotlib
import matplotlib.pyplot as plt

import parzsweep

ap = argparse.ArgumentParser(description=__doc__)
ap.add_argument("scene", nargs="?", help="scene file (default: a generated volume of Gaussian blobs)")
ap.add_argument("--out", default="efficiency.png")
ap.add_argument("--small", action="store_true", help="a 128x128 image, for a quick check")
ap.add_argument("--accept-model-error", action="store_true",
                help="simulate even when the cost model misses its held-out goal (a busy machine's noise)")
args = ap.parse_args()
size = 128 if args.small else 384
scene = args.scene or {"volume": {"generator": "blobs", "size": [96, 96, 96]},
                       "transfer_function": {"preset": "threshold", "threshold": 0.08, "max_opacity": 0.35},
                       "image": {"width": size, "height": size}}
threads = [1, 2, 4, 8, 16, 32, 64, 128, 256]
try:
    runs = parzsweep.simulate(scene, policies="all", threads=threads, tiles="16x16",
                              accept_model_error=args.accept_model_error)
except ValueError as e:  # the profile's model missed its goal on held-out tiles: say so, do not plot
    raise SystemExit(f"sweep.py: {e}\n(rerun on an idle core, or with --accept-model-error to plot anyway)")
for name in [p["name"] for p in parzsweep.policies()]:
    mine = [r for r in runs if r["policy"] == name]
    plt.plot([r["threads"] for r in mine], [r["efficiency"] for r in mine], marker="o", label=name)
plt.xscale("log", base=2)
plt.xlabel("workers P (simulated)")
plt.ylabel("efficiency = work / (P makespan)")
plt.title("policies on " + (args.scene or "generated blobs") + ", 16x16 tiles")
plt.legend()
plt.savefig(args.out, dpi=100)
print(f"wrote {args.out} ({len(runs)} simulated runs, matplotlib {matplotlib.__version__})")
