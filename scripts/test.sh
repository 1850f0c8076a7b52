#!/usr/bin/env bash
# The README's second command (and CI's): install what is missing, build, run every test.
# usage: scripts/test.sh [--sanitize | --containers]
#   --sanitize:   the same suite built with -fsanitize=address,undefined (in build-sanitize/)
#   --containers: also build and run the container image (ctest ContainerImage,
#                 docs/containers.md); it is opt-in because a cold image build takes longer
#                 than the rest of the suite on two cores.
set -euo pipefail
top=$(cd "$(dirname "$0")/.." && pwd)
if [ "${1:-}" = "--containers" ]; then
  "$top/scripts/install-deps.sh" --containers
  export GRANUDAMP_CONTAINER_TEST=1
else
  "$top/scripts/install-deps.sh"
fi
if [ "${1:-}" = "--sanitize" ]; then
  "$top/scripts/build.sh" "$top/build-sanitize" -DGRANUDAMP_SANITIZE=ON -DCMAKE_BUILD_TYPE=RelWithDebInfo
  dir=$top/build-sanitize
  export ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
else
  "$top/scripts/build.sh" "$top/build"
  dir=$top/build
fi
ctest --test-dir "$dir" --output-on-failure -j"$(nproc)"
