#!/usr/bin/env bash
# Simulator validation (docs/simulator.md): for each scene, its profile; then, per policy and
# tiling, the simulated makespan against real runs (P = 1, 2) and emulated runs (P = 4..64).
# Prints a Markdown table row per case and JSON lines to $OUT/validation.jsonl; then the
# renderers outside the kernel against real runs (FOREIGN=0 skips them; docs/simulator.md).
# Usage: bench/validate_simulator.sh [PARZSWEEP] [OUT]   (scenes from ../shared/scenes)
set -euo pipefail
# a bench measures the cost model's error: it simulates on every profile and reports it
export PARZSWEEP_ACCEPT_MODEL_ERROR=1
cd "$(dirname "$0")/.."
cli=${1:-build/default/apps/parzsweep}
out=${2:-out/validate-sim}
scenes=${SCENES:-"fuel lobster mri_head"}
tilings=${TILINGS:-"8x8 16x16"}
against=${AGAINST:-both}  # real, emulated or both
# Emulation scale: sleeps must dwarf the real overhead of each task and band on this machine (a
# wake-up, a lock, a few us of policy code on 2 cores shared by up to 64 threads), which does
# not shrink as the frame does. So the scale is the largest of: 10; 4 s of sleeping per
# one-worker frame; and TARGET_MS (default 2000) ms of emulated makespan, the median over the
# policies of their simulated makespans at that P and tiling. (The first rule alone left
# lobster's 64-worker frames at 98-667 ms, job-sharing 16x16's at 126 ms, where its shares paid
# the host's wake-ups: 5.48 ms emulated at scale 23 against 4.65 ms at 92. The last rule alone, at
# 250 ms, gave fuel scales of 73-185 instead of 330, and its job-sharing at P = 64 went from
# -8.6% to -17.4%.) A policy that splits on timing can need more: lobster 8x8 timestamp-resplit
# at P = 32 emulates 6.7-9.2 ms at the scale 39 these rules give it and settles on the simulated
# 8.96 ms from scale 71 on (docs/simulator.md, run 6). Hence the default of 2000 ms: the
# emulated validation then takes about 75 min here instead of 30 (TARGET_MS=500 for the quicker
# check, whose worst case that one is).
scale_for() { python3 -c "import sys; f, m, t = map(float, sys.argv[1:]); print(max(10, round(4000 / max(f, 1e-6)), round(t / max(m, 1e-6))))" "$1" "$2" "${TARGET_MS:-2000}"; }
# A policy whose decisions hang on timing (timestamp-resplit splits when a worker is idle, job-
# sharing shares with whoever asks first, work-stealing draws victims) can turn a change of a
# fraction of a per cent into another schedule: lobster 16x16 at P = 64, timestamp-resplit
# simulates 6.77 ms at quantum_ms = 1.98 and 5.41 ms at 2.00. So each case is run RUNS (default
# 9) times on both sides, the emulation as it comes and the simulation with JITTER (default
# 0.02) noise on each band's price (the size of an emulated task's own overshoot over its
# modelled time: median +0.2-0.4%, 90th percentile +1.9-2.6%), and the means are compared
# (bench/validation_table.py's rel_err_mean, from the runs each row keeps; the medians,
# rel_err, are kept). Where a case's runs fall into two schedules,
# the median of a few runs jumps from one to the other as the share of each moves by one run,
# while the mean moves with that share by 1/RUNS of the gap: at 5 runs a side, lobster 8x8
# timestamp-resplit P = 32 read +42.9% by medians and +14.7% by means (2026-12-22, out/validate-emu3).
# The mean is also what a user's frames add up to. 9 runs, not 5: more draws a side, the
# step docs/simulator.md left unmeasured.
runs=${RUNS:-9}
jitter=${JITTER:-0.02}
mkdir -p "$out"
pin=(env)
command -v taskset > /dev/null && pin=(taskset -c 0)
: > "$out/validation.jsonl"
for s in $scenes; do
  f=../shared/scenes/$s.json
  [ -f "$f" ] || { echo "SKIPPED: $f not present"; continue; }
  # Against real runs: bench/validate_real.py profiles the scene bracketed by reference frames
  # and measures every policy at P = 1 and 2 with a reference frame before and after each run
  # (the host's speed states; its docstring and docs/simulator.md). Emulation compares the
  # simulation with the same profile, whatever the host's state: no references there.
  if [ "$against" = emulated ]; then
    "${pin[@]}" "$cli" profile "$f" --out "$out/$s.profile.json" > /dev/null 2>&1
  else
    python3 bench/validate_real.py "$cli" "$f" "$out" --tilings $tilings --rounds "${ROUNDS:-2}" --max-rounds "${MAX_ROUNDS:-5}" \
      --repeat "${REPEAT:-5}" --real-ms "${REAL_MS:-400}"
  fi
  frame_ms=$("$cli" simulate --profile "$out/$s.profile.json" --policies fifo --threads 1 --out "$out/sim1" |
             awk '$1 == "fifo" {print $3}')
  rm -rf "$out/sim1"
  echo "<!-- $s: one-worker frame $frame_ms ms in the model -->"
  for t in $tilings; do
    if [ "$against" != real ]; then  # every policy at P = 4..64, RUNS emulations and RUNS simulations each
      for p in 4 8 16 32 64; do
        "$cli" simulate --profile "$out/$s.profile.json" --policies all --threads $p --tiles $t --out "$out/plain" > /dev/null
        mid_ms=$(python3 -c "import json, sys, glob, statistics; print(1e3 * statistics.median(json.load(open(f))['makespan_s'] for f in glob.glob(sys.argv[1] + '/*.json')))" "$out/plain")
        scale=${SCALE:-$(scale_for "$frame_ms" "$mid_ms")}
        echo "<!-- $s $t P=$p: simulated makespans' median $mid_ms ms, emulation scale $scale -->"
        "$cli" simulate --profile "$out/$s.profile.json" --policies all --threads $p --tiles $t --emulate \
          --scale $scale --runs $runs --out "$out/emu" > /dev/null
        "$cli" simulate --profile "$out/$s.profile.json" --policies all --threads $p --tiles $t --jitter $jitter \
          --runs $runs --out "$out/sim" > /dev/null
        python3 - "$out/emu" "$out/sim" "$out/plain" "$s" "$t" "$out/validation.jsonl" "$scale" <<'PY'
import json, sys, glob, os
for f in sorted(glob.glob(sys.argv[1] + "/*.json")):
    emu = json.load(open(f))
    sim, plain = (json.load(open(os.path.join(sys.argv[i], os.path.basename(f)))) for i in (2, 3))
    e_runs, s_runs = emu.get("runs_makespan_s", [emu["makespan_s"]]), sim.get("runs_makespan_s", [sim["makespan_s"]])
    m = emu["makespan_s"]  # the median run's
    row = dict(scene=sys.argv[4], tiles=sys.argv[5], policy=emu["policy"], P=emu["threads"], against="emulated",
               scale=float(sys.argv[7]), measured_ms=1e3 * m, simulated_ms=1e3 * sim["makespan_s"],
               rel_err=(sim["makespan_s"] - m) / m, plain_ms=1e3 * plain["makespan_s"],
               rel_err_plain=(plain["makespan_s"] - m) / m,
               measured_runs_ms=[round(1e3 * x, 4) for x in e_runs], simulated_runs_ms=[round(1e3 * x, 4) for x in s_runs],
               overlap=min(s_runs) <= max(e_runs) and min(e_runs) <= max(s_runs))
    open(sys.argv[6], "a").write(json.dumps(row) + "\n")
    print("| %(scene)s | %(tiles)s | %(policy)s | %(P)d | %(against)s | %(measured_ms).3f | %(simulated_ms).3f | %(rel_err)+.1f%% |" % {**row, "rel_err": 100 * row["rel_err"]})
PY
        rm -rf "$out/sim" "$out/emu" "$out/plain"
      done
    fi
  done
done
python3 bench/validation_table.py "$out/validation.jsonl"  # the tables of docs/simulator.md
# The renderers outside the kernel (docs/simulator.md "Renderers the model was not fitted on"):
# the Mandelbrot and the sleeping renderer, real runs against the simulator at P = 1..64.
# FOREIGN=0 skips them; FOREIGN_MODEL names the built example (default: next to the CLI).
if [ "${FOREIGN:-1}" != 0 ]; then
  foreign=${FOREIGN_MODEL:-$(dirname "$(dirname "$cli")")/foreign_model}
  if [ -x "$foreign" ]; then
    "$foreign" --threads 1,2,4,8,16,32,64 --repeat 3 --frame-ms 300 > "$out/foreign.jsonl"
    python3 bench/foreign_table.py "$out/foreign.jsonl"
  else
    echo "SKIPPED: the foreign renderers: $foreign is not built (a build with PARZ_BUILD_TESTS or PARZ_BUILD_BENCH)"
  fi
fi
