#!/usr/bin/env python3
"""The tables of docs/simulator.md "Renderers the model was not fitted on", from the JSON lines
of examples/foreign_model.cpp (build/default/foreign_model > foreign.jsonl):

  bench/foreign_table.py foreign.jsonl

First the model each renderer's profile chose and its validation (the worst median and p90 over
profile --validate's tilings), then, per renderer and P, the simulated makespan against the
real one over the policies: the median |error| and the worst signed error, with the
synchronisation charged and without it."""
import json
import statistics
import sys


def main(path):
    rows = [json.loads(line) for line in open(path) if line.strip()]
    summary = [r for r in rows if r["bench"] == "foreign_summary"]
    print("| renderer | model | validation: worst median | worst p90 |")
    print("|---|---|---|---|")
    for s in summary:
        print(f"| {s['renderer']} | {s['model']} | {100 * s['validation_worst_median']:.1f}% | "
              f"{100 * s['validation_worst_p90']:.1f}% |")
    cases = {}
    for r in rows:
        if r["bench"] == "foreign_sim_vs_real":
            cases.setdefault((r["renderer"], r["threads"]), []).append(r)
    print()
    print("| renderer | P | charged: median \\|err\\| | worst | uncharged: median \\|err\\| | worst | worst policy (charged) |")
    print("|---|---|---|---|---|---|---|")
    for (renderer, p), cs in cases.items():
        def stats(key):
            errs = [c[key] for c in cs]
            worst = max(errs, key=abs)
            return statistics.median(abs(e) for e in errs), worst
        m, w = stats("rel_err")
        mu, wu = stats("rel_err_unsynchronised")
        wp = max(cs, key=lambda c: abs(c["rel_err"]))["policy"]
        print(f"| {renderer} | {p} | {100 * m:.1f}% | {100 * w:+.1f}% | {100 * mu:.1f}% | {100 * wu:+.1f}% | {wp} |")
    for lo in (8,):
        sel = [c for (r, p), cs in cases.items() if p >= lo and r != "mandelbrot" for c in cs]
        if sel:
            e = [abs(c["rel_err"]) for c in sel]
            eu = [abs(c["rel_err_unsynchronised"]) for c in sel]
            print(f"\nsleeping renderers, P >= {lo}, {len(sel)} cases: charged median {100 * statistics.median(e):.1f}%, "
                  f"worst {100 * max(e):.1f}%; uncharged median {100 * statistics.median(eu):.1f}%, worst {100 * max(eu):.1f}% "
                  "(goal: median <= 5%, worst <= 15%)")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
