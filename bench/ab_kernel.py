#!/usr/bin/env python3
"""A/B of two kernel builds or settings, one thread, on one pinned core (JSON lines).

    bench/ab_kernel.py --a OLD/parzsweep --b NEW/parzsweep [--a-set K=V ...] [--b-set K=V ...]
                       [--scenes ../shared/scenes/{fuel,lobster,cthead,mri_head}.json]
                       [--rounds 3] [--repeat 3] [--core 1] [--instructions] [--render-args "--tile-size 16x16"]
                       [--no-fresh-copies]

Each round renders every scene with A, then with B (`parzsweep render SCENE --threads 1
--no-check --repeat R`), alternating so that the host's speed changes hit both sides alike;
a side's time is the minimum frame of a round, and each round gives a ratio A / B. The two
sides' float images are compared pixel for pixel (`bench_kernel --compare`): a difference is
reported, never hidden. With --instructions, cachegrind (Debian's valgrind, when installed)
counts the instructions of one frame as the difference between --repeat 2 and --repeat 1
(the load, the classification and the start-up cancel out, and so does what the first
frame builds once for later ones: the ray traversal's distance field).

Each side's binary is named by its sha256 in every line; A and B byte-identical with the same
settings is refused (that A/B would time one build against itself).

Each round runs each side from a fresh copy of its binary (--no-fresh-copies: from the file
itself). Where a binary's pages land in the host's memory can move its time by several per
cent: on 2026-12-25 one file ran lobster in 84.0-85.0 ms where eight byte-identical copies of it
ran in 79.3-80.5 ms, and after `echo 3 > /proc/sys/vm/drop_caches` (its pages read in again)
the same file ran in 78.8-79.2 ms. A fixed file is a fixed draw of that placement for the
whole A/B, a bias no alternation cancels; a fresh copy per round makes it one more noise that
the rounds' minimum and their ratios show (docs/results.md, "A binary's placement in memory").

One line per side per round, one per side with instructions, and one summary per scene:
  {"bench": "ab_kernel", "scene": ..., "round": r, "side": "a", "fresh_copy": true, "min_ms": ...}
  {"bench": "ab_kernel", "scene": ..., "side": "a", "instructions_per_frame": ...}
  {"bench": "ab_kernel", "scene": ..., "summary": true, "a_ms": ..., "b_ms": ...,
   "speedup_b": a_ms / b_ms, "round_ratios": [...], "same_pixels": true}
"""
import argparse
import hashlib
import json
import os
import re
import shlex
import shutil
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)


RENDER_ARGS = []  # --render-args: the same extra `render` options for both sides (e.g. a tiling)


def run_render(binary, scene, sets, repeat, out, core=None, prefix=(), env=None):
    """One `parzsweep render`: (the command, its exit status, its stdout and stderr)."""
    cmd = list(prefix)
    if core is not None:
        cmd = ["taskset", "-c", str(core)] + cmd
    cmd += [binary, "render", scene, "--threads", "1", "--no-check", "--repeat", str(repeat), "--out", out] + RENDER_ARGS
    for s in sets:
        cmd += ["--set", s]
    p = subprocess.run(cmd, capture_output=True, text=True, env=env)
    return cmd, p.returncode, p.stdout + p.stderr


def render(*args, **kwargs):
    """run_render(), stopping the A/B when it fails; its output."""
    cmd, rc, text = run_render(*args, **kwargs)
    if rc != 0:
        sys.exit(f"ab_kernel: {' '.join(cmd)} failed ({rc}):\n{text}")
    return text


# Debian 12's valgrind (3.19) does not decode rdtscp on some CPUs, and libhwy (loaded through
# OpenImageIO) runs it in a static initialiser to calibrate its own timer, which parzsweep never
# uses: valgrind then stops the process with SIGILL before main. A one-line stub of that
# function, built here and preloaded, lets cachegrind run; it changes nothing it counts.
HWY_STUB = "namespace hwy { namespace platform { double TimerResolution() { return 1e-9; } } }\n"


def valgrind_env(tmp):
    src, lib = os.path.join(tmp, "hwy_stub.cpp"), os.path.join(tmp, "libhwy_stub.so")
    if not os.path.exists(lib):
        with open(src, "w") as f:
            f.write(HWY_STUB)
        subprocess.run(["c++", "-shared", "-fPIC", "-O1", "-o", lib, src], check=True)
    return dict(os.environ, LD_PRELOAD=lib)


def frame_ms(text, repeat):
    if repeat == 1:
        m = re.search(r"frame ([0-9.]+) ms", text)
    else:
        m = re.search(r"frames: min ([0-9.]+) ms", text)
    if not m:
        sys.exit(f"ab_kernel: no frame time in:\n{text}")
    return float(m.group(1))


def instructions(binary, scene, sets, tmp):
    counts = []
    for repeat in (1, 2):
        out_file = os.path.join(tmp, f"cg.{repeat}.out")
        prefix = ("valgrind", "--tool=cachegrind", "--cache-sim=no", f"--cachegrind-out-file={out_file}")
        _, rc, text = run_render(binary, scene, sets, repeat, os.path.join(tmp, "cg.exr"), prefix=prefix)
        if rc != 0 and "Unrecognised instruction" in text and "libhwy" in text:
            text = render(binary, scene, sets, repeat, os.path.join(tmp, "cg.exr"), prefix=prefix, env=valgrind_env(tmp))
        elif rc != 0:
            sys.exit(f"ab_kernel: cachegrind on {binary} failed ({rc}):\n{text[-2000:]}")
        m = re.search(r"I\s+refs:\s+([0-9,]+)", text)
        if not m:
            sys.exit(f"ab_kernel: no instruction count from cachegrind:\n{text[-2000:]}")
        counts.append(int(m.group(1).replace(",", "")))
    return counts[1] - counts[0]


def fresh_copy(binary, tmp):
    """A new file with the binary's bytes (new page-cache pages, so a new placement in memory)."""
    fd, path = tempfile.mkstemp(prefix="parzsweep.", dir=tmp)
    with os.fdopen(fd, "wb") as dst, open(binary, "rb") as src:
        shutil.copyfileobj(src, dst)
    os.chmod(path, 0o755)
    return path


def sha256_of(path):
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--a", required=True, help="parzsweep binary of side A")
    ap.add_argument("--b", required=True, help="parzsweep binary of side B (may be A's, with other --b-set)")
    ap.add_argument("--a-set", action="append", default=[], help="scene override for A (key.path=value), repeatable")
    ap.add_argument("--b-set", action="append", default=[], help="scene override for B, repeatable")
    ap.add_argument("--scenes", nargs="+",
                    default=[os.path.join(ROOT, "..", "shared", "scenes", f"{s}.json") for s in ("fuel", "lobster", "cthead", "mri_head")])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--repeat", type=int, default=3, help="frames per render (its minimum is the round's time)")
    ap.add_argument("--core", type=int, default=1, help="the core both sides are pinned to")
    ap.add_argument("--render-args", default="",
                    help="extra `parzsweep render` options for both sides, one string (e.g. '--tile-size 16x16')")
    ap.add_argument("--instructions", action="store_true", help="also count one frame's instructions (cachegrind)")
    ap.add_argument("--no-fresh-copies", dest="fresh_copies", action="store_false",
                    help="run each side's binary file itself, not a fresh copy of it per round (see above)")
    ap.add_argument("--bench-kernel", default=os.path.join(ROOT, "build", "release-bench", "bench", "bench_kernel"),
                    help="bench_kernel, for the pixel comparison")
    args = ap.parse_args()
    RENDER_ARGS[:] = shlex.split(args.render_args)
    if args.rounds < 1 or args.repeat < 1:
        sys.exit("ab_kernel: --rounds and --repeat must be at least 1")
    for b in (args.a, args.b, args.bench_kernel):
        if not (os.path.isfile(b) and os.access(b, os.X_OK)):
            sys.exit(f"ab_kernel: {b} is not an executable (build the release-bench preset first)")
    if args.instructions and not shutil.which("valgrind"):
        sys.exit("ab_kernel: --instructions needs valgrind (apt-get install valgrind)")
    scenes = []
    for s in args.scenes:
        if os.path.exists(s):
            scenes.append(s)
        else:
            print(f"SKIPPED: {s} not found", file=sys.stderr)
    if not scenes:
        sys.exit("ab_kernel: no scene found")
    sides = {"a": (args.a, args.a_set), "b": (args.b, args.b_set)}
    # Each binary's content hash goes into every line, so that a result names exactly what it
    # timed; and two byte-identical binaries with the same settings time nothing (a rebuild
    # that did not happen once made such an A/B look like a measured change).
    digest = {side: sha256_of(binary) for side, (binary, _) in sides.items()}
    if digest["a"] == digest["b"] and args.a_set == args.b_set:
        sys.exit(f"ab_kernel: A and B are the same binary (sha256 {digest['a'][:16]}...) with the same settings")
    with tempfile.TemporaryDirectory(prefix="ab_kernel.") as tmp:
        for scene in scenes:
            name = os.path.splitext(os.path.basename(scene))[0]
            times = {"a": [], "b": []}
            for r in range(args.rounds):
                for side, (binary, sets) in sides.items():
                    out = os.path.join(tmp, f"{side}.exr")
                    run = fresh_copy(binary, tmp) if args.fresh_copies else binary
                    try:
                        ms = frame_ms(render(run, scene, sets, args.repeat, out, core=args.core), args.repeat)
                    finally:
                        if run != binary:
                            os.remove(run)
                    times[side].append(ms)
                    print(json.dumps({"bench": "ab_kernel", "scene": name, "round": r, "side": side, "binary": binary,
                                      "sha256": digest[side], "fresh_copy": args.fresh_copies, "set": sets, "min_ms": ms}),
                          flush=True)
            cmp = subprocess.run([args.bench_kernel, "--compare", os.path.join(tmp, "a.exr"), os.path.join(tmp, "b.exr")],
                                 capture_output=True, text=True)
            if cmp.returncode != 0:
                sys.exit(f"ab_kernel: bench_kernel --compare failed:\n{cmp.stdout}{cmp.stderr}")
            same = json.loads(cmp.stdout.strip().splitlines()[-1]).get("differing_pixels") == 0
            summary = {"bench": "ab_kernel", "scene": name, "summary": True, "a_ms": min(times["a"]), "b_ms": min(times["b"]),
                       "speedup_b": min(times["a"]) / min(times["b"]),
                       "round_ratios": [round(a / b, 4) for a, b in zip(times["a"], times["b"])], "same_pixels": same,
                       "a_sha256": digest["a"], "b_sha256": digest["b"], "render_args": args.render_args}
            if args.instructions:
                for side, (binary, sets) in sides.items():
                    n = instructions(binary, scene, sets, tmp)
                    summary[f"{side}_instructions"] = n
                    print(json.dumps({"bench": "ab_kernel", "scene": name, "side": side, "instructions_per_frame": n}), flush=True)
                summary["instruction_ratio_b"] = summary["a_instructions"] / summary["b_instructions"]
            print(json.dumps(summary), flush=True)
            if not same:
                print(f"ab_kernel: {name}: the two sides' images differ", file=sys.stderr)


if __name__ == "__main__":
    main()
