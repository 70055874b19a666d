#!/usr/bin/env bash
# Simulator validation (docs/simulator.md): for each scene, its profile; then, per policy and
# tiling, the simulated makespan against real runs (P = 1, 2) and emulated runs (P = 4..64).
# Prints a Markdown table row per case and JSON lines to $OUT/validation.jsonl.
# Usage: bench/validate_simulator.sh [PARZSWEEP] [OUT]   (scenes from ../shared/scenes)
set -euo pipefail
cd "$(dirname "$0")/.."
cli=${1:-build/default/apps/parzsweep}
out=${2:-out/validate-sim}
scenes=${SCENES:-"fuel lobster mri_head"}
tilings=${TILINGS:-"8x8 16x16"}
against=${AGAINST:-both}  # real, emulated or both
# Emulation scale: sleeps must dwarf the real overhead of a task on this machine (a wake-up, a
# lock, a few us of policy code on 2 cores shared by up to 64 threads), so a cheap frame gets
# a large scale: about 4 s of sleeping per frame at one worker, and at least 10x.
scale_for() { python3 -c "import sys; print(max(10, round(4000 / max(float(sys.argv[1]), 1e-3))))" "$1"; }
mkdir -p "$out"
pin=(env)
command -v taskset > /dev/null && pin=(taskset -c 0)
: > "$out/validation.jsonl"
for s in $scenes; do
  f=../shared/scenes/$s.json
  [ -f "$f" ] || { echo "SKIPPED: $f not present"; continue; }
  # This host switches between speed states about 1.35x apart (mri_head's reference frame: 775-
  # 800 ms in one, 990-1115 in the other, minutes apart; docs/simulator.md). A reference frame
  # (fifo, 8x8 tiles, one thread pinned to the profile's core, fastest of 3) brackets the profile,
  # which is kept only if the two agree within 5% (up to 3 tries), and each policy's real runs,
  # whose times are also reported scaled by reference-at-profiling / reference-during-the-runs.
  # Emulation compares the simulation with the same profile, whatever the host's state: no
  # references there.
  ref_ms() {
    "${pin[@]}" "$cli" render "$f" --policy fifo --threads 1 --tiles 8x8 --no-check --repeat 3 --report "$out/ref.json" > /dev/null
    python3 -c "import json, sys; print(min(x['makespan_s'] for x in json.load(open(sys.argv[1]))['frames']) * 1e3)" "$out/ref.json"
  }
  for try in 1 2 3; do
    [ "$against" = emulated ] || ra=$(ref_ms)
    "${pin[@]}" "$cli" profile "$f" --out "$out/$s.profile.json" > /dev/null 2>&1
    [ "$against" = emulated ] && break
    rb=$(ref_ms)
    ref0=$(python3 -c "import sys; a, b = map(float, sys.argv[1:]); print((a + b) / 2)" "$ra" "$rb")
    echo "<!-- $s: profile try $try, reference before $ra ms, after $rb ms -->"
    python3 -c "import sys; a, b = map(float, sys.argv[1:]); sys.exit(abs(b / a - 1) > 0.05)" "$ra" "$rb" && break
  done
  frame_ms=$("$cli" simulate --profile "$out/$s.profile.json" --policies fifo --threads 1 --out "$out/sim1" |
             awk '$1 == "fifo" {print $3}')
  rm -rf "$out/sim1"
  scale=${SCALE:-$(scale_for "$frame_ms")}
  echo "<!-- $s: one-worker frame $frame_ms ms in the model, emulation scale $scale -->"
  for t in $tilings; do
    for pol in $("$cli" policies | awk '/^[a-z]/ {print $1}'); do
      [ "$against" = emulated ] || ref=$(ref_ms)
      : > "$out/policy.jsonl"
      [ "$against" = emulated ] || for p in 1 2; do
        run=("$cli"); [ $p = 1 ] && run=("${pin[@]}" "$cli")
        # the fastest of REPEAT frames (default 5), as the profile keeps each rect's fastest pass:
        # the first frame runs cold, and single frames on this host vary by 10-25% (docs/simulator.md)
        "${run[@]}" render "$f" --policy "$pol" --threads $p --tiles $t --no-check --repeat "${REPEAT:-5}" --report "$out/real.json" > /dev/null
        "$cli" simulate --profile "$out/$s.profile.json" --policies "$pol" --threads $p --tiles $t --out "$out/sim" > /dev/null
        python3 - "$out/real.json" "$out/sim" "$s" "$t" "$pol" $p real "$out/policy.jsonl" "$ref0" "$ref" <<'PY'
import json, sys, glob
real = json.load(open(sys.argv[1])); sim = json.load(open(sorted(glob.glob(sys.argv[2] + "/*-%st.json" % sys.argv[6]))[0]))
frames = [f["makespan_s"] for f in real.get("frames", [real])]
measured = min(frames)
err = (sim["makespan_s"] - measured) / measured
row = dict(scene=sys.argv[3], tiles=sys.argv[4], policy=sys.argv[5], P=int(sys.argv[6]), against=sys.argv[7],
           measured_ms=1e3 * measured, simulated_ms=1e3 * sim["makespan_s"], rel_err=err,
           frames_ms=[round(1e3 * x, 3) for x in frames])
open(sys.argv[8], "a").write(json.dumps(row) + "\n")
print("| %(scene)s | %(tiles)s | %(policy)s | %(P)d | %(against)s | %(measured_ms).2f | %(simulated_ms).2f | %(rel_err)+.1f%% |" % {**row, "rel_err": 100 * err})
PY
        rm -rf "$out/sim"
      done
      # the reference again after the policy's runs: the correction uses the mean of the two, and
      # a case whose references differ by more than 5% ran across a change of the host's state
      if [ "$against" != emulated ]; then
        ref_after=$(ref_ms)
        python3 - "$out/policy.jsonl" "$out/validation.jsonl" "$ref0" "$ref" "$ref_after" <<'PY'
import json, sys
ref0, before, after = map(float, sys.argv[3:6])
now = (before + after) / 2
for line in open(sys.argv[1]):
    row = json.loads(line)
    corrected = row["measured_ms"] * ref0 / now
    row.update(reference_at_profile_ms=ref0, reference_before_ms=before, reference_after_ms=after,
               stable=abs(after / before - 1) <= 0.05, corrected_ms=corrected,
               rel_err_corrected=(row["simulated_ms"] - corrected) / corrected)
    open(sys.argv[2], "a").write(json.dumps(row) + "\n")
PY
      fi
    done
    if [ "$against" != real ]; then  # every policy at P = 4..64: one emulated and one simulated invocation
      "$cli" simulate --profile "$out/$s.profile.json" --policies all --threads 4,8,16,32,64 --tiles $t --emulate \
        --scale $scale --out "$out/emu" > /dev/null
      "$cli" simulate --profile "$out/$s.profile.json" --policies all --threads 4,8,16,32,64 --tiles $t --out "$out/sim" > /dev/null
      python3 - "$out/emu" "$out/sim" "$s" "$t" "$out/validation.jsonl" <<'PY'
import json, sys, glob, os
for f in sorted(glob.glob(sys.argv[1] + "/*.json")):
    real = json.load(open(f)); sim = json.load(open(os.path.join(sys.argv[2], os.path.basename(f))))
    err = (sim["makespan_s"] - real["makespan_s"]) / real["makespan_s"]
    row = dict(scene=sys.argv[3], tiles=sys.argv[4], policy=real["policy"], P=real["threads"], against="emulated",
               measured_ms=1e3 * real["makespan_s"], simulated_ms=1e3 * sim["makespan_s"], rel_err=err)
    open(sys.argv[5], "a").write(json.dumps(row) + "\n")
    print("| %(scene)s | %(tiles)s | %(policy)s | %(P)d | %(against)s | %(measured_ms).2f | %(simulated_ms).2f | %(rel_err)+.1f%% |" % {**row, "rel_err": 100 * err})
PY
      rm -rf "$out/sim" "$out/emu"
    fi
  done
done
python3 bench/validation_table.py "$out/validation.jsonl"  # the tables of docs/simulator.md
