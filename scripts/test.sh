#!/usr/bin/env bash
# The README's second command (and CI's): install what is missing, build, run every test.
# usage: scripts/test.sh [--sanitize]   (--sanitize: -fsanitize=address,undefined build)
set -euo pipefail
top=$(cd "$(dirname "$0")/.." && pwd)
"$top/scripts/install-deps.sh"
if [ "${1:-}" = "--sanitize" ]; then
  "$top/scripts/build.sh" "$top/build-sanitize" -DGRANUDAMP_SANITIZE=ON -DCMAKE_BUILD_TYPE=RelWithDebInfo
  dir=$top/build-sanitize
  export ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
else
  "$top/scripts/build.sh" "$top/build"
  dir=$top/build
fi
ctest --test-dir "$dir" --output-on-failure -j"$(nproc)"
