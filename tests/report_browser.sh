#!/usr/bin/env bash
# The report as a person sees it: parzsweep simulates and renders a small generated scene,
# writes report.html and a Chrome trace; the HTML and every SVG must parse as XML, headless
# Chromium must load the page with the charts in its DOM and nothing failing to load, and the
# trace must be JSON with one slice per task. Usage: report_browser.sh PARZSWEEP WORKDIR
set -euo pipefail
cli=$1
work=$2
rm -rf "$work" && mkdir -p "$work"
browser=$(command -v chromium || command -v chromium-browser || true)
if [ -z "$browser" ]; then
  echo "SKIPPED: no chromium on PATH (scripts/bootstrap installs Debian's chromium)"
  exit 0
fi
cat > "$work/scene.json" <<'JSON'
{"volume": {"generator": "blobs", "size": [40, 40, 40]},
 "transfer_function": {"preset": "threshold", "threshold": 0.08, "max_opacity": 0.35},
 "image": {"width": 96, "height": 96}}
JSON
"$cli" profile "$work/scene.json" --out "$work/profile.json" --repeat 1 > "$work/profile.txt"
"$cli" simulate --profile "$work/profile.json" --threads 1,4,16 --tiles 8x8 --out "$work/runs" > "$work/sim.txt"
"$cli" render "$work/scene.json" --threads 2 --policy job-sharing:band_rows=1,min_rows=1 --tiles 4x4 \
  --report "$work/runs/real.json" --out "$work/frame.png" > /dev/null
"$cli" report "$work/runs" --out "$work/report.html" --image "$work/frame.png" --trace "$work/trace.json" > /dev/null

npol=$("$cli" policies | grep -c '^[a-z]')   # policy names start their lines
python3 - "$work" "$npol" <<'PY'
import json, sys, xml.etree.ElementTree as ET
work, policies = sys.argv[1], int(sys.argv[2])
root = ET.parse(f"{work}/report.html").getroot()          # XHTML: must parse as XML
ns = {"h": "http://www.w3.org/1999/xhtml", "s": "http://www.w3.org/2000/svg"}
svgs = root.findall(".//s:svg", ns)
classes = [s.get("class", "") for s in svgs]
assert any(c.startswith("gantt") for c in classes), classes
assert any(c.startswith("heatmap") for c in classes), classes
assert sum(c.startswith("curves") for c in classes) == 2, classes
rows = root.findall(".//h:table[@class='runs']/h:tr", ns)
assert len(rows) == 1 + policies * 3 + 1, len(rows)          # header, every policy x 3 P, the real run
t = json.load(open(f"{work}/trace.json"))
slices = [e for e in t["traceEvents"] if e["ph"] == "X"]
first = json.load(open(sorted(__import__("glob").glob(f"{work}/runs/*.json"))[0]))
assert len(slices) == len(first["tasks"]), (len(slices), len(first["tasks"]))
assert all("rect" in e["args"] and "counters" in e["args"] for e in slices)
print(f"report: {len(svgs)} SVG charts, {len(rows) - 1} table rows, trace with {len(slices)} slices: parse ok")
PY

profile_dir=$(mktemp -d)
flags=(--headless --no-sandbox --disable-gpu --disable-quic --no-first-run --disable-background-networking
       --disable-component-update --disable-sync --user-data-dir="$profile_dir" --enable-logging=stderr --v=0)
timeout 120 "$browser" "${flags[@]}" --dump-dom "file://$work/report.html" > "$work/dom.html" 2> "$work/chromium.log" || {
  echo "chromium failed:"; tail -20 "$work/chromium.log"; exit 1; }
timeout 120 "$browser" "${flags[@]}" --screenshot="$work/report.png" --window-size=1300,2400 \
  "file://$work/report.html" > /dev/null 2>> "$work/chromium.log" || true
rm -rf "$profile_dir"
for cls in 'class="gantt"' 'class="heatmap"' 'class="curves speedup"' 'class="curves efficiency"' 'class="task"'; do
  grep -q "$cls" "$work/dom.html" || { echo "DOM lacks $cls"; exit 1; }
done
if grep -Ei "ERR_FILE_NOT_FOUND|Failed to load|net::ERR" "$work/chromium.log"; then
  echo "chromium reported a load failure"; exit 1
fi
echo "chromium: the report's charts are in the DOM, nothing failed to load ($(wc -c < "$work/dom.html") bytes of DOM)"
