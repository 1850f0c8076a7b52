#!/usr/bin/env bash
# The README's first command: install what is missing, build, run the quick scene, then
# the main job: the demo sweep (examples/sweeps/demo.json) into out/demo.sqlite.
set -euo pipefail
top=$(cd "$(dirname "$0")/.." && pwd)
"$top/scripts/install-deps.sh"
"$top/scripts/build.sh" "$top/build"
mkdir -p "$top/out/quick"
"$top/build/app/granudamp" run "$top/examples/scenes/quick.json" --out "$top/out/quick"
echo "result.json and series.csv are in $top/out/quick" >&2
# A second run resumes the sweep: the finished jobs are kept and the table printed again.
"$top/build/app/granudamp" sweep "$top/examples/sweeps/demo.json" --db "$top/out/demo.sqlite"
