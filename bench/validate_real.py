#!/usr/bin/env python3
"""The simulator against real runs of the kernel, one scene (docs/simulator.md).

Usage: bench/validate_real.py PARZSWEEP SCENE.json OUTDIR [--tilings 8x8 16x16] [--rounds 2]
                              [--max-rounds 5] [--repeat 5] [--real-ms 400]

Profiles the scene on one pinned core, then measures every policy of the registry at P = 1
and 2 for each tiling and compares the fastest frame with the simulated makespan. Appends one
JSON line per case to OUTDIR/validation.jsonl and writes the profile to OUTDIR/SCENE.profile.json.

This host switches between speed states about 1.35x apart, minutes apart (docs/simulator.md).
So every measurement is paired in time with a *reference frame* (fifo, 8x8 tiles, at the same
thread count; P = 1 pinned to the profile's core):

- the profile is bracketed by references and kept only when the two agree within 5% and the
  profile prices the reference frame within 5% of their mean (up to 3 tries, else the try
  closest to that): that mean, ref0, is the host's state the model was measured in;
- then, for each tiling and P, the policies run one after another with a reference between
  each two: ref, A, ref, B, ..., ref. A run is *in the profile's state* when the references on
  either side of it (seconds before and after) both lie within 5% of ref0. Policies without
  ROUNDS runs in that state run again, up to MAX_ROUNDS tries each, and a case's in-state time
  is the fastest of its in-state runs: measured in the state the model was, with nothing of the
  simulation in the choice (it looks at the reference frames only). The fastest, as everywhere
  here: the profile keeps each rect's fastest pass, a run its fastest frame, so the model
  prices a frame without interference, and the measurement it is compared with is the least
  disturbed one (work-stealing on lobster 8x8 at P = 2 ran one process at 90.7 ms, every frame,
  and the next at 67.3, both between references of 63.5-65.4 ms). The fifo 8x8 cases are the
  reference frame itself, so their selection is not independent of what they measure.
- every run is also reported corrected by ref0 / the mean of its two references (the median
  over the runs whose two references agree within 5%), and raw (the fastest of every try).

Every run, references included, renders at least REPEAT frames and at least REAL_MS ms of
frames and keeps the fastest: the profile keeps each rect's fastest pass, and a reference with
fewer tries at the fast state than the run it corrects biases the correction (the first
version timed references on 3 frames against 34-67 for fuel's runs; its worst stable case,
fuel job-sharing 8x8 at P = 2, read -4% raw and +17% corrected).
"""
import argparse
import glob
import json
import math
import os
import shutil
import statistics
import subprocess
import sys

from validation_table import agree, in_state_runs  # one definition of the host's state for both


def run(cmd):
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)


class Bench:
    def __init__(self, cli, scene, out, repeat, real_ms):
        self.cli, self.scene, self.out = cli, scene, out
        self.repeat, self.real_ms = repeat, real_ms
        self.pin = ["taskset", "-c", "0"] if shutil.which("taskset") else []
        self.frame_ms = None  # one thread, fifo 8x8; sets the number of frames per run

    def frames(self, p):
        if self.frame_ms is None:
            return self.repeat
        return max(self.repeat, math.ceil(self.real_ms * p / max(self.frame_ms, 1e-3)))

    def render(self, policy, p, tiles):
        """The fastest frame's makespan in ms, and every frame's."""
        report = os.path.join(self.out, "real.json")
        cmd = (self.pin if p == 1 else []) + [self.cli, "render", self.scene, "--policy", policy, "--threads",
                                              str(p), "--tiles", tiles, "--no-check", "--repeat",
                                              str(self.frames(p)), "--report", report]
        run(cmd)
        real = json.load(open(report))
        frames = [1e3 * f["makespan_s"] for f in real.get("frames", [real])]
        return min(frames), frames

    def reference(self, p):
        return self.render("fifo", p, "8x8")[0]

    def simulate(self, profile, policy, p, tiles):
        d = os.path.join(self.out, "sim")
        shutil.rmtree(d, ignore_errors=True)
        run([self.cli, "simulate", "--profile", profile, "--policies", policy, "--threads", str(p), "--tiles", tiles,
             "--out", d])
        ms = 1e3 * json.load(open(sorted(glob.glob(d + "/*-%dt.json" % p))[0]))["makespan_s"]
        shutil.rmtree(d, ignore_errors=True)
        return ms


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("cli")
    ap.add_argument("scene")
    ap.add_argument("out")
    ap.add_argument("--tilings", nargs="+", default=["8x8", "16x16"])
    ap.add_argument("--rounds", type=int, default=2, help="runs in the profile's state wanted per case")
    ap.add_argument("--max-rounds", type=int, default=5, help="tries per case at most")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--real-ms", type=float, default=400)
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    name = os.path.splitext(os.path.basename(a.scene))[0]
    b = Bench(a.cli, a.scene, a.out, a.repeat, a.real_ms)
    b.frame_ms = b.reference(1)  # a probe: sets how many frames each run renders
    profile = os.path.join(a.out, name + ".profile.json")
    # the profile's passes: as many tries at the fast state as a run's frames (each grid pass is
    # about one frame; 2 passes, the default, left fuel's 0.3 s profile pricing the reference
    # frame at 16.0 ms against 12.9 measured around it, 12 passes within 3% in 5 of 5 tries)
    passes = min(100, max(2, math.ceil(b.frames(1) / 3)))
    tries = []  # (how far from agreeing, try, profile, ref0, priced)
    for attempt in range(1, 4):
        before = {p: b.reference(p) for p in (1, 2)}
        path = os.path.join(a.out, f"{name}.profile.try{attempt}.json")
        run(b.pin + [a.cli, "profile", a.scene, "--repeat", str(passes), "--out", path])
        after = {p: b.reference(p) for p in (1, 2)}
        ref0 = {p: (before[p] + after[p]) / 2 for p in (1, 2)}
        priced = b.simulate(path, "fifo", 1, "8x8")
        print(f"<!-- {name}: profile try {attempt} ({passes} passes), reference before {before[1]:.2f} ms, after "
              f"{after[1]:.2f} ms (at 2 threads {before[2]:.2f}, {after[2]:.2f}); the profile prices it at "
              f"{priced:.2f} ms -->", flush=True)
        # kept when the host held still around it and it was measured in that state: the second
        # test selects on one case, fifo 8x8 at P = 1, whose error is small by construction
        tries.append((max(abs(after[1] / before[1] - 1), abs(priced / ref0[1] - 1)), attempt, path, ref0, priced))
        if tries[-1][0] <= 0.05:
            break
    _, attempt, path, ref0, priced = min(tries, key=lambda t: t[0])  # none agreed: the closest try
    os.replace(path, profile)
    for _, _, other, _, _ in tries:
        if os.path.exists(other):
            os.remove(other)
    print(f"<!-- {name}: profile try {attempt} kept -->", flush=True)
    policies = [line.split()[0] for line in subprocess.run([a.cli, "policies"], check=True, capture_output=True,
                                                           text=True).stdout.splitlines()
                if line[:1].isalpha() and line[:1].islower()]
    with open(os.path.join(a.out, "validation.jsonl"), "a") as jsonl:
        for tiles in a.tilings:
            for p in (1, 2):
                sim = {pol: b.simulate(profile, pol, p, tiles) for pol in policies}
                runs = {pol: [] for pol in policies}  # (fastest ms, reference before, after)
                def in_state(pol):  # its runs so far in the profile's state
                    return in_state_runs(ref0[p], [m for m, _, _ in runs[pol]], [(r0, r1) for _, r0, r1 in runs[pol]])
                ref = b.reference(p)
                for _ in range(a.max_rounds):
                    todo = [pol for pol in policies if len(in_state(pol)) < a.rounds]
                    if not todo:
                        break
                    for pol in todo:
                        best, _ = b.render(pol, p, tiles)
                        nxt = b.reference(p)
                        runs[pol].append((best, ref, nxt))
                        ref = nxt
                for pol in policies:
                    rs = runs[pol]
                    same = in_state(pol)
                    corrected = [m * ref0[p] / ((r0 + r1) / 2) for m, r0, r1 in rs]
                    stable = [c for c, (_, r0, r1) in zip(corrected, rs) if agree(r0, r1)]
                    measured = min(m for m, _, _ in rs)
                    corr = statistics.median(stable or corrected)
                    row = dict(scene=name, tiles=tiles, policy=pol, P=p, against="real", measured_ms=measured,
                               profile_passes=passes, profile_tries=attempt, profile_prices_reference_ms=priced,
                               simulated_ms=sim[pol], rel_err=(sim[pol] - measured) / measured,
                               reference_at_profile_ms=ref0[p], rounds=len(rs), stable_rounds=len(stable),
                               stable=bool(stable), corrected_ms=corr, rel_err_corrected=(sim[pol] - corr) / corr,
                               in_state_rounds=len(same),
                               rounds_ms=[round(m, 3) for m, _, _ in rs],
                               references_ms=[[round(r0, 3), round(r1, 3)] for _, r0, r1 in rs],
                               corrected_rounds_ms=[round(c, 3) for c in corrected])
                    if same:
                        m = min(same)
                        row.update(in_state_ms=m, rel_err_in_state=(sim[pol] - m) / m)
                    jsonl.write(json.dumps(row) + "\n")
                    jsonl.flush()
                    print(f"| {name} | {tiles} | {pol} | {p} | real | {measured:.2f} | {sim[pol]:.2f} | "
                          f"{100 * row['rel_err']:+.1f}% | corr. {100 * row['rel_err_corrected']:+.1f}% | "
                          + (f"in state {100 * row['rel_err_in_state']:+.1f}% ({len(same)} of {len(rs)})"
                             if same else f"never in state ({len(rs)} tries)") + " |", flush=True)


if __name__ == "__main__":
    try:
        main()
    except subprocess.CalledProcessError as e:
        sys.exit(f"validate_real.py: {' '.join(e.cmd)} failed ({e.returncode}): {e.stderr.decode(errors='replace')}")
