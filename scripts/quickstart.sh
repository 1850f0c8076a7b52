#!/usr/bin/env bash
# The README's first command: install what is missing, build the binary, and run the main job, the
# demo sweep (examples/sweeps/demo.json) into out/demo.sqlite. Running it again resumes
# the sweep: finished jobs are kept and the table is printed again.
#
#   scripts/quickstart.sh [--server http://HOST:PORT]
#
# With --server the demo sweep is submitted to a running `granudamp serve` (docs/api.md)
# and followed there instead of running in this process.
set -euo pipefail
top=$(cd "$(dirname "$0")/.." && pwd)
# Only what the main job needs: the build's packages and the granudamp binary. The test
# command (scripts/test.sh) installs the suite's packages and builds the tests.
"$top/scripts/install-deps.sh" --build
# A unity build: about half the compilers' CPU time of a file-by-file one (CMakeLists.txt).
"$top/scripts/build.sh" "$top/build" --target granudamp -DGRANUDAMP_UNITY_BUILD=ON
mkdir -p "$top/out"
if [[ "${1:-}" == "--server" ]]; then
  exec "$top/build/app/granudamp" sweep "$top/examples/sweeps/demo.json" --server "${2:?--server needs an address}"
fi
"$top/build/app/granudamp" sweep "$top/examples/sweeps/demo.json" --db "$top/out/demo.sqlite"
