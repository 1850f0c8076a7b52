#!/usr/bin/env bash
# The README's first command: install what is missing, build, run the main job.
set -euo pipefail
top=$(cd "$(dirname "$0")/.." && pwd)
"$top/scripts/install-deps.sh"
"$top/scripts/build.sh" "$top/build"
mkdir -p "$top/out/quick"
"$top/build/app/granudamp" run "$top/examples/scenes/quick.json" --out "$top/out/quick"
echo "result.json and series.csv are in $top/out/quick" >&2
