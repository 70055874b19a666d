#!/usr/bin/env bash
# bench/report_screenshot.sh [PARZSWEEP] [OUT.png]: the picture of the report's top that the
# README shows. Runs the demo (the built-in scene: every policy real at 1-2 threads, then
# simulated to 256 workers) in a scratch directory and photographs the top of its
# report.html in headless Chromium, 1400 px wide.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cli=${1:-$root/build/default/apps/parzsweep}
out=${2:-$root/docs/images/report-top.png}
command -v chromium >/dev/null || { echo "report_screenshot: chromium missing (scripts/bootstrap installs it)" >&2; exit 1; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
(cd "$work" && "$cli" demo >demo.log 2>&1) || { tail -20 "$work/demo.log"; exit 1; }
timeout 120 chromium --headless --no-sandbox --disable-gpu --hide-scrollbars --window-size=1400,1100 \
  --screenshot="$work/shot.png" "file://$work/demo-out/report.html" >/dev/null 2>&1
mkdir -p "$(dirname "$out")"
cp "$work/shot.png" "$out"
echo "report_screenshot: wrote $out ($(du -h "$out" | cut -f1)) from $("$cli" --version)"
