#!/usr/bin/env bash
# render --distribute under mpirun (docs/distributed.md): for R = 1..4 ranks x every
# rank strategy x local policies fifo and work-stealing, the image must be bit-identical to the
# serial render and every pixel rendered exactly once (from the merged trace in run.json); a
# rank that throws mid-frame must end the run with its message and a non-zero exit within
# seconds; a scene that is bad on one rank only must be refused on all. Usage:
#   mpi_render.sh PARZSWEEP WORKDIR [quick]     (quick: one case of each kind, for sanitizer builds)
set -euo pipefail
cli=$1
work=$2
quick=${3:-}
rm -rf "$work" && mkdir -p "$work"
if ! command -v mpirun >/dev/null; then
  echo "SKIPPED: no mpirun on PATH (scripts/bootstrap installs openmpi-bin and libopenmpi-dev)"
  exit 0
fi
if "$cli" render /dev/null --distribute static 2>&1 | grep -q "built without MPI"; then
  echo "SKIPPED: $cli was built without MPI (install libopenmpi-dev and reconfigure)"
  exit 0
fi
# as root in a container: OpenMPI refuses root without these; shared memory and self only
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
export OMPI_MCA_btl=self,vader OMPI_MCA_pml=ob1 OMPI_MCA_mtl='^ofi,psm,psm2' OMPI_MCA_rmaps_base_oversubscribe=1
mpi=(mpirun --allow-run-as-root --oversubscribe --bind-to none)
cat > "$work/scene.json" <<'JSON'
{"volume": {"generator": "marschner-lobb", "size": [25, 25, 25]},
 "transfer_function": {"preset": "threshold", "threshold": 0.3, "max_opacity": 0.6},
 "image": {"width": 72, "height": 56}}
JSON
strategies=(static dynamic:batch=3 cost-lpt)
policies=(fifo work-stealing)
ranks=(1 2 3 4)
if [ "$quick" = quick ]; then strategies=(dynamic:batch=3); policies=(work-stealing); ranks=(3); fi
n=0
for r in "${ranks[@]}"; do
  for s in "${strategies[@]}"; do
    for p in "${policies[@]}"; do
      out="$work/r$r-${s%%:*}-$p"
      timeout -k 10 120 "${mpi[@]}" -np "$r" "$cli" render "$work/scene.json" --distribute "$s" --policy "$p" --threads 2 \
        --tiles 6x5 --report "$out.json" --out "$out.exr" > "$out.txt" 2>&1 || { cat "$out.txt"; echo "FAIL: R=$r $s $p exit $?"; exit 1; }
      n=$((n + 1))
    done
  done
done
python3 - "$work" <<'PY'
import glob, json, sys
work = sys.argv[1]
bad = 0
for path in sorted(glob.glob(f"{work}/r*.json")):
    j = json.load(open(path))
    w, h = j["image"]["width"], j["image"]["height"]
    cover = [0] * (w * h)
    for t in j["tasks"]:
        x0, y0, x1, y1 = t["rect"]
        for y in range(y0, y1):
            for x in range(x0, x1):
                cover[y * w + x] += 1
    problems = []
    if not j["error"]["identical"]: problems.append("image differs from the serial render")
    if any(c != 1 for c in cover): problems.append(f"{sum(c != 1 for c in cover)} pixels not rendered exactly once")
    if len(j["per_rank"]) != j["ranks"]: problems.append("per_rank does not list every rank")
    if sum(p["tiles"] for p in j["per_rank"]) != j["tile_count"]: problems.append("tiles per rank do not add up")
    if j["ranks"] > 1 and j["messages"]["count"] < 2 * (j["ranks"] - 1): problems.append("too few messages counted")
    if j["threads"] != j["ranks"] * j["threads_per_rank"]: problems.append("threads != ranks x threads_per_rank")
    workers = {t["worker"] for t in j["tasks"]}
    if max(workers) >= j["threads"]: problems.append("a task on a worker outside ranks x threads")
    for p in problems:
        print(f"FAIL: {path}: {p}")
    bad += bool(problems)
print(f"{len(glob.glob(f'{work}/r*.json')) - bad} distributed renders bit-identical, every pixel once")
sys.exit(1 if bad else 0)
PY
echo "$n cases ran"

# the report and the Chrome trace: one lane (Gantt) and one track (trace) per rank and thread
r=${ranks[-1]}
one="$work/r$r-${strategies[0]%%:*}-${policies[0]}.json"
"$cli" report "$one" --out "$work/report.html" --trace "$work/trace.json" > /dev/null
python3 - "$work" "$r" <<'PY'
import json, sys
work, ranks = sys.argv[1], int(sys.argv[2])
t = json.load(open(f"{work}/trace.json"))["traceEvents"]
procs = {e["pid"] for e in t if e.get("name") == "process_name"}
slices = [e for e in t if e["ph"] == "X"]
assert procs == set(range(ranks)), f"process tracks {sorted(procs)}, expected one per rank"
assert slices and all(e["pid"] < ranks and e["tid"] < 2 for e in slices), "a slice outside ranks x threads"
html = open(f"{work}/report.html").read()
assert f"r{ranks - 1} t1" in html, "the Gantt chart does not label lanes by rank and thread"
print(f"report and trace: {len(procs)} rank tracks, {len(slices)} slices")
PY

# a rank that throws mid-frame: its message, a non-zero exit, no hang. Every mpirun here runs
# under timeout -k 10: once (CI, 2026-12-20, the host loaded by another job) this run outlived
# its 60 s and then ctest's 600 s, because a plain timeout only sends TERM and waits; now a hang
# is killed 10 s later and reads as one (exit 124 or 137)
start=$(date +%s)
set +e
timeout -k 10 60 "${mpi[@]}" -np 3 "$cli" render "$work/scene.json" --distribute dynamic:batch=2 --threads 1 --fail-rank 1 \
  > "$work/fail.txt" 2>&1
rc=$?
set -e
took=$(( $(date +%s) - start ))
grep -q "rank 1: injected failure" "$work/fail.txt" || { cat "$work/fail.txt"; echo "FAIL: the failing rank's message is missing"; exit 1; }
[ "$rc" -ne 0 ] && [ "$rc" -ne 124 ] && [ "$rc" -ne 137 ] || { cat "$work/fail.txt"; echo "FAIL: a failed rank gave exit $rc"; exit 1; }
echo "a rank that throws: exit $rc after $took s, with its message"

# a failing rank that is given no tile (one tile, three ranks: static gives it to rank 2) fails all the same: the case
# above cannot tell, on a loaded machine, whether rank 1 got a batch before rank 0 took them all
set +e
timeout -k 10 60 "${mpi[@]}" -np 3 "$cli" render "$work/scene.json" --distribute static --threads 1 --tiles 1x1 --fail-rank 1 \
  > "$work/fail-idle.txt" 2>&1
rc=$?
set -e
grep -q "rank 1: injected failure (--fail-rank 1) after 0 tiles" "$work/fail-idle.txt" \
  || { cat "$work/fail-idle.txt"; echo "FAIL: the idle failing rank's message is missing"; exit 1; }
[ "$rc" -ne 0 ] && [ "$rc" -ne 124 ] && [ "$rc" -ne 137 ] || { cat "$work/fail-idle.txt"; echo "FAIL: an idle failed rank gave exit $rc"; exit 1; }
echo "a rank that throws with no tile: exit $rc, with its message"

# --fail-rank beyond the job's ranks was ignored (the run "passed" the failure test): refused
set +e
timeout -k 10 60 "${mpi[@]}" -np 2 "$cli" render "$work/scene.json" --distribute static --threads 1 --fail-rank 5 \
  > "$work/fail-range.txt" 2>&1
rc=$?
set -e
grep -q -- "--fail-rank 5: the job has ranks 0..1" "$work/fail-range.txt" \
  || { cat "$work/fail-range.txt"; echo "FAIL: --fail-rank past the ranks was not refused"; exit 1; }
[ "$rc" -eq 1 ] || { cat "$work/fail-range.txt"; echo "FAIL: --fail-rank past the ranks gave exit $rc"; exit 1; }
echo "--fail-rank past the ranks: refused, exit $rc"

# a scene that is bad on one rank only: every rank refuses, the run exits non-zero
echo '{"volume": {"path": "missing-volume.nrrd"}}' > "$work/bad.json"
set +e
timeout -k 10 60 "${mpi[@]}" -np 1 "$cli" render "$work/scene.json" --distribute static : \
  -np 1 "$cli" render "$work/bad.json" --distribute static > "$work/badrank.txt" 2>&1
rc=$?
set -e
grep -q "rank 1: .*missing-volume.nrrd" "$work/badrank.txt" || { cat "$work/badrank.txt"; echo "FAIL: the bad rank's message is missing"; exit 1; }
grep -q "rank 0: stopping: set-up failed on another rank" "$work/badrank.txt" || { cat "$work/badrank.txt"; echo "FAIL: rank 0 did not refuse"; exit 1; }
[ "$rc" -ne 0 ] && [ "$rc" -ne 124 ] && [ "$rc" -ne 137 ] || { echo "FAIL: exit $rc"; exit 1; }
echo "bad input on one rank: refused on all (exit $rc)"

# an unknown strategy or parameter is a usage error before MPI starts
set +e
"$cli" render "$work/scene.json" --distribute round-robin > "$work/usage.txt" 2>&1
rc=$?
set -e
[ "$rc" -eq 2 ] && grep -q "unknown rank strategy 'round-robin' (valid: static, dynamic, cost-lpt)" "$work/usage.txt" \
  || { cat "$work/usage.txt"; echo "FAIL: unknown strategy gave exit $rc"; exit 1; }
echo "ok"
