#!/usr/bin/python3
"""What row bands cost on the real kernel (docs/policies.md).

    bench/bands.py [--base OLD_PARZSWEEP] [--rounds 3] [--threads 2] [--scenes mri_head,lobster,cthead]

Renders each shared scene at 2 threads (--threads 1: one thread pinned to core 0, where no
policy splits or shares, so that the cost of bands alone shows), 8x8 tiles, under the policies that keep tiles whole
(fifo, work-stealing) and the banded ones (job-sharing, timestamp-resplit at 4 and 16 rows),
in alternating rounds (each round runs every case once, in turn, so that the host's busy
spells fall on all of them alike), `--repeat 3` frames per run. With --base, each case also
runs on that binary (an older build) in the same round, for a before/after table. Prints a
JSON line per run, then a Markdown table of each case's minimum frame time and its points,
with both as a ratio to the better whole-tile policy of the same binary.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CASES = ["fifo", "work-stealing", "job-sharing", "job-sharing:band_rows=16,min_rows=16",
         "timestamp-resplit", "timestamp-resplit:band_rows=16,min_rows=16"]
WHOLE = ("fifo", "work-stealing")


def run(binary, scene, policy, tmp, threads):
    report = os.path.join(tmp, "run.json")
    pin = ["taskset", "-c", "0"] if threads == 1 else []
    cmd = pin + [binary, "render", scene, "--threads", str(threads), "--tiles", "8x8", "--policy", policy,
           "--repeat", "3", "--no-check", "--report", report]
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    with open(report) as f:
        r = json.load(f)
    return {"frame_s_min": r["frame_s_min"], "points": r["counters"]["points"],
            "fragments": r["counters"]["fragments"], "splits": r["splits"], "shares": r["shares"]}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--binary", default=os.path.join(ROOT, "build/default/apps/parzsweep"))
    ap.add_argument("--base", help="an older parzsweep to compare with, in the same rounds")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--scenes", default="mri_head,lobster,cthead")
    a = ap.parse_args()
    scenes_dir = os.path.join(ROOT, "..", "shared", "scenes")
    bins = [("new", a.binary)] + ([("base", a.base)] if a.base else [])
    best = {}
    with tempfile.TemporaryDirectory() as tmp:
        for scene in a.scenes.split(","):
            path = os.path.join(scenes_dir, scene + ".json")
            if not os.path.exists(path):
                print(f"bands: skip {scene}: {path} not found", file=sys.stderr)
                continue
            for rnd in range(a.rounds):
                for policy in CASES:
                    for tag, binary in bins:
                        r = run(binary, path, policy, tmp, a.threads)
                        line = {"bench": "bands", "threads": a.threads, "scene": scene, "binary": tag, "policy": policy, "round": rnd, **r}
                        print(json.dumps(line), flush=True)
                        k = (scene, tag, policy)
                        if k not in best or r["frame_s_min"] < best[k]["frame_s_min"]:
                            best[k] = r
    print()
    print("| scene | binary | policy | min frame ms | x whole | points | x whole | splits | shares |")
    print("|---|---|---|---|---|---|---|---|---|")
    for (scene, tag, policy), r in best.items():
        whole = [best[(scene, tag, w)] for w in WHOLE if (scene, tag, w) in best]
        t0 = min(w["frame_s_min"] for w in whole)
        p0 = min(w["points"] for w in whole)
        print(f"| {scene} | {tag} | {policy} | {r['frame_s_min'] * 1e3:.1f} | {r['frame_s_min'] / t0:.3f} | "
              f"{r['points'] / 1e6:.2f} M | {r['points'] / p0:.3f} | {r['splits']} | {r['shares']} |")


if __name__ == "__main__":
    main()
