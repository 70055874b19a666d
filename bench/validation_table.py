#!/usr/bin/env python3
"""docs/simulator.md's tables from bench/validate_simulator.sh's validation.jsonl.

Usage: bench/validation_table.py [OUT/validation.jsonl]   (default out/validate-sim/validation.jsonl)

Against real runs: one row per scene, tiling and P, one column per policy, each cell
"measured / simulated ms (error)" and, where the run has drift references, the error after
scaling the measured time by reference-at-profiling / reference-during-the-runs (the mean of
the references just before and after each run; bench/validate_real.py's rows give the median
over the rounds whose two references agree within 5%, "[stable/rounds]", and "state changed"
where no round's did). Against emulated runs: median, 90th percentile and worst |error| per
policy, and per scene and P, in two readings: the median of the simulated runs (with jitter)
against the median of the emulated runs, and their means (the reading the goal is judged
on since 2026-12-22: docs/simulator.md says why); where the rows have them, the same for one deterministic
simulation ("plain") and the count of cases whose simulated and emulated ranges overlap,
then the worst cases with both ranges.
"""
import json
import statistics
import sys


def pct(v):
    return f"{100 * v:.1f}%"


def quantile(xs, q):
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(q * len(xs)))]


def agree(a, b):
    """Two times of the reference frame that the validation takes for one state of the host."""
    return abs(b / a - 1) <= 0.05


def in_state_runs(ref0, runs_ms, references_ms):
    """bench/validate_real.py's runs in the profile's state: those whose references on either side
    both lie within 5% of the one at profiling (ref0)."""
    return [m for m, (a, b) in zip(runs_ms, references_ms) if agree(ref0, a) and agree(ref0, b)]


def in_state(row):
    """A row's in-state time: the fastest of its runs in the profile's state."""
    ok = in_state_runs(row["reference_at_profile_ms"], row["rounds_ms"], row["references_ms"])
    row["in_state_rounds"] = len(ok)
    if ok:
        row["in_state_ms"] = min(ok)
        row["rel_err_in_state"] = (row["simulated_ms"] - min(ok)) / min(ok)
    else:
        row.pop("rel_err_in_state", None)


def main():
    path = sys.argv[1] if len(sys.argv) > 1 else "out/validate-sim/validation.jsonl"
    rows = [json.loads(line) for line in open(path) if line.strip()]
    for r in rows:
        if "references_ms" in r and "rounds_ms" in r:
            in_state(r)  # recomputed, so that older rows (the median of the runs) read the same
    real = [r for r in rows if r["against"] == "real"]
    if real:
        policies = list(dict.fromkeys(r["policy"] for r in real))
        print("| scene | tiles | P | " + " | ".join(policies) + " |")
        print("|---" * (3 + len(policies)) + "|")
        keys = list(dict.fromkeys((r["scene"], r["tiles"], r["P"]) for r in real))
        for key in keys:
            cells = []
            for pol in policies:
                m = [r for r in real if (r["scene"], r["tiles"], r["P"]) == key and r["policy"] == pol]
                if not m:
                    cells.append("")
                    continue
                r = m[0]
                cell = f"{r['measured_ms']:.1f} / {r['simulated_ms']:.1f} ({100 * r['rel_err']:+.0f}%)"
                if "rel_err_corrected" in r:
                    cell += f", corr. {100 * r['rel_err_corrected']:+.0f}%" + ("" if r.get("stable", True) else " (state changed)")
                    if "rel_err_in_state" in r:
                        cell += f", in state {100 * r['rel_err_in_state']:+.0f}%"
                    elif "in_state_rounds" in r:
                        cell += ", never in state"
                cells.append(cell)
            print(f"| {key[0]} | {key[1]} | {key[2]} | " + " | ".join(cells) + " |")
        raw = [abs(r["rel_err"]) for r in real]
        print(f"\nreal: {len(raw)} cases, median |error| {pct(statistics.median(raw))}, worst {pct(max(raw))}")
        corr = [abs(r["rel_err_corrected"]) for r in real if "rel_err_corrected" in r]
        if corr:
            print(f"real, corrected for the host's drift: median |error| {pct(statistics.median(corr))}, "
                  f"worst {pct(max(corr))}")
            stable = [abs(r["rel_err_corrected"]) for r in real if r.get("stable")]
            if stable:
                print(f"real, corrected, cases whose references before and after agree within 5%"
                      f"{' (in at least one round)' if 'rounds' in real[0] else ''}: {len(stable)}, "
                      f"median |error| {pct(statistics.median(stable))}, worst {pct(max(stable))}")
            for p in sorted({r["P"] for r in real}):
                cp = [abs(r["rel_err_corrected"]) for r in real if "rel_err_corrected" in r and r["P"] == p]
                if cp:
                    print(f"real, corrected, P = {p}: {len(cp)} cases, median |error| {pct(statistics.median(cp))}, "
                          f"worst {pct(max(cp))}")
            ins = [r for r in real if "rel_err_in_state" in r]
            if any("in_state_rounds" in r for r in real):
                e = [abs(r["rel_err_in_state"]) for r in ins]
                print(f"real, measured in the profile's state (both references within 5% of the one at profiling): "
                      f"{len(ins)} of {len(real)} cases" + (f", median |error| {pct(statistics.median(e))}, worst "
                                                          f"{pct(max(e))}; above 15%: {sum(x > 0.15 for x in e)}" if e else ""))
                for p in sorted({r["P"] for r in ins}):
                    e = [abs(r["rel_err_in_state"]) for r in ins if r["P"] == p]
                    print(f"real, in the profile's state, P = {p}: {len(e)} cases, median |error| "
                          f"{pct(statistics.median(e))}, worst {pct(max(e))}")
                e = [abs(r["rel_err_in_state"]) for r in ins if (r["policy"], r["tiles"]) != ("fifo", "8x8")]
                if e:
                    print(f"real, in the profile's state, without fifo 8x8 (the reference frame itself): {len(e)} cases, "
                          f"median |error| {pct(statistics.median(e))}, worst {pct(max(e))}")
            # the noise floor: the reference frame (fifo 8x8, as profiled) measured during the runs
            # against itself at profiling, a perfect model's error; and two references a run apart
            refs = [(r["scene"], r["P"], r["reference_at_profile_ms"], x) for r in real
                    for pair in r.get("references_ms", []) for x in pair]
            if refs:
                e = sorted(abs(x / r0 - 1) for _, _, r0, x in refs)
                print(f"noise floor, the reference frame during the runs against itself at profiling: {len(e)} "
                      f"measurements, median {pct(statistics.median(e))}, p90 {pct(quantile(e, 0.9))}, worst {pct(max(e))}")
                for p in sorted({q for _, q, _, _ in refs}):
                    ep = [abs(x / r0 - 1) for _, q, r0, x in refs if q == p]
                    print(f"noise floor, P = {p}: median {pct(statistics.median(ep))}, p90 {pct(quantile(ep, 0.9))}, "
                          f"worst {pct(max(ep))}")
                pairs = sorted(abs(b / a - 1) for r in real for a, b in r.get("references_ms", []))
                print(f"noise floor, the two references around one run (seconds apart): {len(pairs)} pairs, median "
                      f"{pct(statistics.median(pairs))}, p90 {pct(quantile(pairs, 0.9))}, worst {pct(max(pairs))}")
            drift = [0.5 * (r["reference_before_ms"] + r["reference_after_ms"]) / r["reference_at_profile_ms"]
                     for r in real if "reference_before_ms" in r]
            drift += [0.5 * (b + a) / r["reference_at_profile_ms"]
                      for r in real for b, a in r.get("references_ms", [])]
            if drift:
                print(f"reference frame during the runs / at profiling: {min(drift):.3f} .. {max(drift):.3f}")
    emu = [r for r in rows if r["against"] == "emulated"]
    for r in emu:
        if "measured_runs_ms" in r:  # recomputed, so that older rows have it too
            m = statistics.mean(r["measured_runs_ms"])
            r["rel_err_mean"] = (statistics.mean(r["simulated_runs_ms"]) - m) / m
    if emu:
        readings = [("rel_err", "the median of the simulated runs (with jitter) against the median of the emulated runs")]
        if all("rel_err_mean" in r for r in emu):
            readings.append(("rel_err_mean", "the mean of the simulated runs (with jitter) against the mean of the emulated runs"))
        for key, what in readings:
            emulated_tables(emu, key, what)
        plain = [abs(r["rel_err_plain"]) for r in emu if "rel_err_plain" in r]
        if plain:
            print(f"\nemulated, one deterministic simulation against the emulated median: median |error| "
                  f"{pct(statistics.median(plain))}, worst {pct(max(plain))}; above 15%: {sum(x > 0.15 for x in plain)}")
        ranged = [r for r in emu if "measured_runs_ms" in r]
        if ranged:
            print(f"emulated: simulated and emulated ranges overlap in {sum(r['overlap'] for r in ranged)} of {len(ranged)} "
                  f"cases ({len(ranged[0]['measured_runs_ms'])} runs a side)")
            print("\n| scene | tiles | policy | P | emulated ms, median / mean (range) | simulated ms, median / mean (range) "
                  "| error of medians | error of means | one plain simulation |")
            print("|---|---|---|---|---|---|---|---|---|")
            worst = sorted(ranged, key=lambda r: -max(abs(r["rel_err"]), abs(r.get("rel_err_mean", 0))))[:8]
            for r in worst:
                em, sm = r["measured_runs_ms"], r["simulated_runs_ms"]
                print(f"| {r['scene']} | {r['tiles']} | {r['policy']} | {r['P']} | {r['measured_ms']:.3f} / "
                      f"{statistics.mean(em):.3f} ({min(em):.3f}..{max(em):.3f}) | {r['simulated_ms']:.3f} / "
                      f"{statistics.mean(sm):.3f} ({min(sm):.3f}..{max(sm):.3f}) | {100 * r['rel_err']:+.1f}% | "
                      f"{100 * r.get('rel_err_mean', float('nan')):+.1f}% | {100 * r['rel_err_plain']:+.1f}% |")


def emulated_tables(emu, key, what):
    """Median, 90th percentile and worst |error| per policy and per scene and P, for one reading."""
    print(f"\nemulated, {what}:")
    print("\n| policy | cases | median | p90 | worst |\n|---|---|---|---|---|")
    for pol in dict.fromkeys(r["policy"] for r in emu):
        e = [abs(r[key]) for r in emu if r["policy"] == pol]
        print(f"| {pol} | {len(e)} | {pct(statistics.median(e))} | {pct(quantile(e, 0.9))} | {pct(max(e))} |")
    ps = sorted(set(r["P"] for r in emu))
    print("\n| scene | " + " | ".join(f"P={p}" for p in ps) + " |\n" + "|---" * (1 + len(ps)) + "|")
    for scene in dict.fromkeys(r["scene"] for r in emu):
        cells = []
        for p in ps:
            e = [abs(r[key]) for r in emu if r["scene"] == scene and r["P"] == p]
            cells.append(f"{pct(statistics.median(e))} (worst {pct(max(e))})" if e else "")
        print(f"| {scene} | " + " | ".join(cells) + " |")
    e = [abs(r[key]) for r in emu]
    below = sum(r[key] < 0 for r in emu)
    print(f"\nemulated ({key}): {len(e)} cases, median |error| {pct(statistics.median(e))}, worst {pct(max(e))}; "
          f"above 15%: {sum(x > 0.15 for x in e)}, above 5%: {sum(x > 0.05 for x in e)}; simulated below emulated: {below}")

if __name__ == "__main__":
    main()
