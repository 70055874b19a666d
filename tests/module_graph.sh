#!/usr/bin/env bash
# The module graph of docs/architecture.md, checked: every #include "parz/MODULE/..." in a
# module's sources and headers names the module itself or one it may use. (CMake's link graph
# stops most strays, but not one that a transitive dependency's include path lets through.)
set -euo pipefail
root=${1:-$(cd "$(dirname "$0")/.." && pwd)}
declare -A allowed=(
  [base]="base"
  [scheduling]="scheduling base"
  [policies]="policies scheduling base"
  [distributed]="distributed scheduling base"
  [analysis]="analysis distributed scheduling base"
  [sweep]="sweep base"
  [apps/adapter]="adapter sweep scheduling base"
)
bad=0 checked=0
for module in "${!allowed[@]}"; do
  [ -d "$root/$module" ] || { echo "FAIL: module directory $module is missing"; exit 1; }
  while IFS= read -r hit; do
    file=${hit%%:*}
    used=$(sed -E 's/.*#include "parz\/([a-z_]+)\/.*/\1/' <<<"$hit")
    checked=$((checked + 1))
    if ! grep -qw -- "$used" <<<"${allowed[$module]}"; then
      echo "FAIL: ${file#"$root"/} ($module) includes parz/$used/, outside its allowed modules: ${allowed[$module]}"
      bad=1
    fi
  done < <(grep -rHE '^[[:space:]]*#include "parz/[a-z_]+/' --include='*.hpp' --include='*.cpp' --include='*.h' "$root/$module" || true)
done
[ "$bad" -eq 0 ] || exit 1
[ "$checked" -gt 50 ] || { echo "FAIL: only $checked includes found: is $root the source tree?"; exit 1; }
echo "module graph: $checked includes of ${#allowed[@]} modules, each within its allowed modules"
