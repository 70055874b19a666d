#!/usr/bin/env bash
# The code a page shows is the code that is built and run: each fenced block that follows a
# line `<!-- snippet: PATH -->` in docs/*.md must equal the file PATH of the source tree, byte
# for byte (the programs themselves are built and run by their own tests).
set -euo pipefail
root=${1:-$(cd "$(dirname "$0")/.." && pwd)}
checked=0 bad=0
for doc in "$root"/docs/*.md; do
  while IFS= read -r path; do
    checked=$((checked + 1))
    [ -f "$root/$path" ] || { echo "FAIL: ${doc#"$root"/} shows $path, which does not exist"; bad=1; continue; }
    # the block: from the first ``` line after the marker to the next ``` line, fences excluded
    block=$(awk -v p="$path" '
      $0 == "<!-- snippet: " p " -->" { want = 1; next }
      want == 1 && /^```/ { want = 2; next }
      want == 2 && /^```/ { exit }
      want == 2 { print }' "$doc")
    if [ "$block" != "$(cat "$root/$path")" ]; then
      echo "FAIL: ${doc#"$root"/}'s block for $path differs from the file; copy the file into the page (after scripts/format):"
      diff <(printf '%s\n' "$block") "$root/$path" | head -20 || true
      bad=1
    fi
  done < <(sed -n 's/^<!-- snippet: \(.*\) -->$/\1/p' "$doc")
done
[ "$bad" -eq 0 ] || exit 1
[ "$checked" -ge 2 ] || { echo "FAIL: only $checked snippets found in $root/docs"; exit 1; }
echo "doc snippets: $checked blocks, each the file it names"
