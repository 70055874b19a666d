#!/usr/bin/env python3
"""The error table of bench/device_validate.sh: simulated makespan against real runs.

Usage: bench/device_table.py OUT SCENE... [--device TEXT]

Reads OUT/SCENE.real/results.jsonl and OUT/SCENE.simulated/results.jsonl (two sweeps of the
same cases), pairs the cases by policy, parameters, threads and tiling, and compares the
simulated makespan with the median real makespan over the repeats. Prints a Markdown table
(rows: policies; columns: P; cells: the median |error| over scenes and tilings, and the worst
signed error) and a summary against the goal of docs/simulator.md (median |error| <= 5%,
worst <= 15%), and writes one JSON line per case to OUT/device_validation.jsonl.
"""
import argparse
import json
import os
import statistics
import sys


def lines(path):
    with open(path) as f:
        return [json.loads(l) for l in f if l.strip()]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out")
    ap.add_argument("scenes", nargs="+")
    ap.add_argument("--device", default="")
    a = ap.parse_args()
    cases = []
    for s in a.scenes:
        real_path = os.path.join(a.out, s + ".real", "results.jsonl")
        sim_path = os.path.join(a.out, s + ".simulated", "results.jsonl")
        if not (os.path.exists(real_path) and os.path.exists(sim_path)):
            print(f"SKIPPED: {s}: no results in {a.out} (the scene was not run)")
            continue
        real = {}
        for l in lines(real_path):
            real.setdefault((l["policy"], l["params"], l["threads"], l["tiles"]), []).append(l["makespan_s"])
        for l in lines(sim_path):
            k = (l["policy"], l["params"], l["threads"], l["tiles"])
            if k not in real:
                continue
            measured = statistics.median(real[k])
            err = (l["makespan_s"] - measured) / measured if measured > 0 else 0.0
            cases.append({"scene": s, "policy": k[0], "params": k[1], "threads": k[2], "tiles": k[3],
                          "real_makespan_s": measured, "real_runs_s": real[k], "simulated_makespan_s": l["makespan_s"],
                          "rel_err": err, "makespan_over_common_bound": l.get("makespan_over_common_bound")})
    if not cases:
        print("SKIPPED: no case to compare")
        return 0
    with open(os.path.join(a.out, "device_validation.jsonl"), "w") as f:
        for c in cases:
            f.write(json.dumps(c) + "\n")
    ps = sorted({c["threads"] for c in cases})
    policies = []
    for c in cases:
        if c["policy"] not in policies:
            policies.append(c["policy"])
    print(f"simulated makespan against the median of the real runs{', ' + a.device if a.device else ''}: "
          f"median |error| over {len(set(c['scene'] for c in cases))} scenes x {len(set(c['tiles'] for c in cases))} "
          f"tilings (worst signed error); + is simulated slower than real\n")
    print("| policy | " + " | ".join(f"P = {p}" for p in ps) + " |")
    print("|---|" + "---|" * len(ps))
    for pol in policies:
        cells = []
        for p in ps:
            errs = [c["rel_err"] for c in cases if c["policy"] == pol and c["threads"] == p]
            if not errs:
                cells.append("-")
                continue
            worst = max(errs, key=abs)
            cells.append(f"{100 * statistics.median(abs(e) for e in errs):.1f}% ({100 * worst:+.1f}%)")
        print(f"| {pol} | " + " | ".join(cells) + " |")
    errs = [abs(c["rel_err"]) for c in cases]
    med, worst = statistics.median(errs), max(errs)
    print(f"\nall {len(cases)} cases: median |error| {100 * med:.1f}%, worst {100 * worst:.1f}%; goal (median <= 5%, "
          f"worst <= 15%): {'met' if med <= 0.05 and worst <= 0.15 else 'not met'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
