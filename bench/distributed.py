#!/usr/bin/env python3
"""Benchmarks of render --distribute (docs/distributed.md).

For each shared scene present (../shared/scenes: fuel, lobster, mri_head, cthead):
  1. R x T = 2 x 1 under mpirun, every rank strategy, against the same frame on one process
     with 2 threads (render --threads 2), alternating, the faster of --rounds runs each;
     message count and bytes; each rank's read of the volume (load_s) against a broadcast of
     its samples from rank 0 (--measure-broadcast).
  2. The simulator's rank level against real mpirun runs, R = 2, 3, 4 x 1 thread, every
     strategy, local policy fifo, 8x8 tiles (this machine has 2 cores: R = 3, 4 share them).
  3. The simulated rank-level speedup from 1 to 64 ranks x 16 threads for each strategy
     (work-stealing inside each rank, 32x32 tiles).
JSON lines go to OUT/distributed.jsonl; with --doc FILE the generated section of FILE (between
the markers) is replaced by the tables. About 6 minutes here.

  bench/distributed.py [--cli build/default/apps/parzsweep] [--out out/distributed] [--doc docs/distributed.md]
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BEGIN, END = "<!-- distributed.py: begin -->", "<!-- distributed.py: end -->"
ENV = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1", OMPI_MCA_btl="self,vader",
           OMPI_MCA_pml="ob1", OMPI_MCA_mtl="^ofi,psm,psm2", OMPI_MCA_rmaps_base_oversubscribe="1")
MPI = ["mpirun", "--allow-run-as-root", "--oversubscribe", "--bind-to", "none"]


def run(cmd, **kw):
    r = subprocess.run(cmd, env=ENV, capture_output=True, text=True, **kw)
    if r.returncode != 0:
        sys.exit(f"distributed.py: {' '.join(cmd)} failed ({r.returncode}):\n{r.stdout}\n{r.stderr}")
    return r.stdout


def progress(msg):
    print(f"distributed.py: {msg}", file=sys.stderr, flush=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cli", default=os.path.join(ROOT, "build/default/apps/parzsweep"))
    ap.add_argument("--out", default=os.path.join(ROOT, "out/distributed"))
    ap.add_argument("--doc", help="replace the generated section of this Markdown file")
    ap.add_argument("--scenes", default="fuel,lobster,mri_head,cthead")
    ap.add_argument("--rounds", type=int, default=3)
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    strategies = [l.split()[0] for l in run([a.cli, "strategies"]).splitlines() if l and not l.startswith(" ")]
    lines = open(os.path.join(a.out, "distributed.jsonl"), "w")
    rows_rt, rows_val, rows_sim, skipped = [], [], [], []

    def emit(rec):
        lines.write(json.dumps(rec) + "\n")
        lines.flush()

    for s in a.scenes.split(","):
        scene = os.path.join(ROOT, "..", "shared", "scenes", f"{s}.json")
        if not os.path.exists(scene):
            print(f"distributed.py: SKIPPED {s}: {scene} not found", file=sys.stderr)
            skipped.append(s)
            continue
        rep = os.path.join(a.out, f"{s}.run.json")
        # 1. 2 ranks x 1 thread against 1 process x 2 threads
        for st in strategies:
            progress(f"{s}: 2 ranks x 1 thread, {st}, against 1 x 2 threads ({a.rounds} rounds each)")
            mpi_ms, one_ms, last = [], [], None
            for _ in range(a.rounds):
                run(MPI + ["-np", "2", a.cli, "render", scene, "--distribute", st, "--policy", "fifo", "--threads", "1",
                           "--no-check", "--measure-broadcast", "--report", rep])
                last = json.load(open(rep))
                mpi_ms.append(1e3 * last["frame_s"])
                run([a.cli, "render", scene, "--policy", "fifo", "--threads", "2", "--no-check", "--report", rep])
                one_ms.append(1e3 * json.load(open(rep))["frame_s"])
            rec = {"bench": "distributed", "case": "ranks_vs_threads", "scene": s, "strategy": last["distribute"],
                   "ranks": 2, "threads_per_rank": 1, "frame_ms_min": min(mpi_ms), "one_process_2_threads_ms_min": min(one_ms),
                   "messages": last["messages"]["count"], "bytes": last["messages"]["bytes"],
                   "load_s": [r["load_s"] for r in last["per_rank"]],
                   "broadcast_s": [r.get("broadcast_s") for r in last["per_rank"]],
                   "tiles_per_rank": [r["tiles"] for r in last["per_rank"]]}
            emit(rec)
            rows_rt.append(rec)
        # 2. the rank simulator against real runs, T = 1
        prof = os.path.join(a.out, f"{s}.profile.json")
        if not os.path.exists(prof):
            progress(f"{s}: profiling (one thread)")
            run(["taskset", "-c", "0", a.cli, "profile", scene, "--repeat", "1", "--out", prof])
        for r in (2, 3, 4):
            for st in strategies:
                progress(f"{s}: {r} ranks x 1 thread, {st}: real against simulated")
                real = []
                for _ in range(2):
                    run(MPI + ["-np", str(r), a.cli, "render", scene, "--distribute", st, "--policy", "fifo",
                               "--threads", "1", "--no-check", "--report", rep])
                    real.append(json.load(open(rep))["makespan_s"])
                simdir = os.path.join(a.out, "sim")
                run([a.cli, "simulate", "--profile", prof, "--ranks", str(r), "--threads", "1", "--policies", "fifo",
                     "--distribute", st, "--tiles", "8x8", "--out", simdir])
                sim = [json.load(open(os.path.join(simdir, f))) for f in os.listdir(simdir) if f.endswith(f"-{r}r1t.json")]
                sim_ms = 1e3 * sim[0]["makespan_s"]
                real_ms = 1e3 * min(real)
                rec = {"bench": "distributed", "case": "simulator_vs_real", "scene": s, "strategy": st, "ranks": r,
                       "threads_per_rank": 1, "real_makespan_ms": real_ms, "simulated_makespan_ms": sim_ms,
                       "error": (sim_ms - real_ms) / real_ms}
                emit(rec)
                rows_val.append(rec)
                for f in os.listdir(simdir):
                    os.remove(os.path.join(simdir, f))
        # 3. simulated speedup to 64 ranks x 16 threads
        if s in ("lobster", "mri_head"):
            progress(f"{s}: simulated ranks 1..64 x 16 threads")
            simdir = os.path.join(a.out, f"sim-{s}")
            run([a.cli, "simulate", "--profile", prof, "--ranks", "1,2,4,8,16,32,64", "--threads", "16", "--policies",
                 "work-stealing", "--tiles", "32x32", "--out", simdir])
            for f in sorted(os.listdir(simdir)):
                j = json.load(open(os.path.join(simdir, f)))
                rec = {"bench": "distributed", "case": "simulated_speedup", "scene": s, "strategy": j["distribute"],
                       "ranks": j["ranks"], "threads_per_rank": 16, "makespan_ms": 1e3 * j["makespan_s"],
                       "frame_ms": 1e3 * j["frame_s"], "work_ms": 1e3 * j["work_s"],
                       "speedup": j["work_s"] / j["makespan_s"], "messages": j["messages"]["count"],
                       "bytes": j["messages"]["bytes"]}
                emit(rec)
                rows_sim.append(rec)
    lines.close()

    md = [BEGIN, "", f"Generated by `bench/distributed.py --doc docs/distributed.md` on {time.strftime('%Y-%m-%d')} "
          "(this 2-core machine; frame times are the fastest of the rounds).", ""]
    if skipped:
        md += [f"Skipped (not in ../shared/scenes): {', '.join(skipped)}.", ""]
    md += ["### 2 ranks x 1 thread against 1 process x 2 threads", "",
           "| scene | strategy | 2 x 1 ms | 1 x 2 ms | ratio | tiles per rank | messages | bytes | read per rank ms | broadcast ms |",
           "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows_rt:
        md.append(f"| {r['scene']} | {r['strategy']} | {r['frame_ms_min']:.1f} | {r['one_process_2_threads_ms_min']:.1f} | "
                  f"{r['frame_ms_min'] / r['one_process_2_threads_ms_min']:.2f} | {'/'.join(map(str, r['tiles_per_rank']))} | "
                  f"{r['messages']} | {r['bytes']} | {' / '.join(f'{1e3 * x:.0f}' for x in r['load_s'])} | "
                  f"{1e3 * r['broadcast_s'][0]:.0f} |")
    if rows_val:
        errs = [abs(r["error"]) for r in rows_val]
        fit = [abs(r["error"]) for r in rows_val if r["ranks"] == 2]
        md += ["", "### The rank simulator against real runs (1 thread per rank, fifo, 8x8 tiles)", "",
               f"Median |error| {100 * statistics.median(errs):.1f}%, worst {100 * max(errs):.1f}% over {len(errs)} cases; "
               f"at R = 2 (one rank per core) median {100 * statistics.median(fit):.1f}%, worst {100 * max(fit):.1f}%.", "",
               "| scene | strategy | R | real ms | simulated ms | error |", "|---|---|---|---|---|---|"]
        for r in rows_val:
            md.append(f"| {r['scene']} | {r['strategy']} | {r['ranks']} | {r['real_makespan_ms']:.1f} | "
                      f"{r['simulated_makespan_ms']:.1f} | {100 * r['error']:+.1f}% |")
    for s in sorted({r["scene"] for r in rows_sim}):
        md += ["", f"### Simulated speedup, {s}: ranks x 16 threads (work-stealing per rank, 32x32 tiles)", "",
               "| strategy | " + " | ".join(f"R={r}" for r in (1, 2, 4, 8, 16, 32, 64)) + " | messages at 64 |",
               "|---|" + "---|" * 8]
        for st in sorted({r["strategy"] for r in rows_sim if r["scene"] == s}):
            cells = {r["ranks"]: r for r in rows_sim if r["scene"] == s and r["strategy"] == st}
            md.append(f"| {st} | " + " | ".join(f"{cells[r]['speedup']:.1f}" if r in cells else "" for r in (1, 2, 4, 8, 16, 32, 64))
                      + f" | {cells[64]['messages'] if 64 in cells else ''} |")
    md += ["", END]
    text = "\n".join(md)
    print(text)
    if a.doc:
        doc = open(a.doc).read()
        if BEGIN not in doc or END not in doc:
            sys.exit(f"distributed.py: {a.doc} has no generated section ({BEGIN} ... {END})")
        doc = doc[:doc.index(BEGIN)] + text + doc[doc.index(END) + len(END):]
        tmp = a.doc + ".part"
        open(tmp, "w").write(doc)
        os.replace(tmp, a.doc)
        progress(f"wrote {a.doc}")


if __name__ == "__main__":
    main()
