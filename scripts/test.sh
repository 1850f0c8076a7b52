#!/usr/bin/env bash
# The README's second command (and CI's): install what is missing, build, run every test.
# usage: scripts/test.sh [--sanitize | --containers]
#   --sanitize:   the same suite built with -fsanitize=address,undefined (in build-sanitize/)
#   --containers: the container test (ctest ContainerImage, docs/containers.md) builds the
#                 image from source (docker/Dockerfile's default target, as a user would)
#                 instead of putting the suite's own binary on its runtime stage; opt-in
#                 because that compiles everything a second time.
set -euo pipefail
top=$(cd "$(dirname "$0")/.." && pwd)
"$top/scripts/install-deps.sh"
if [ "${1:-}" = "--containers" ]; then export GRANUDAMP_CONTAINER_IMAGE=source; fi
if [ "${1:-}" = "--sanitize" ]; then
  "$top/scripts/build.sh" "$top/build-sanitize" -DGRANUDAMP_SANITIZE=ON -DCMAKE_BUILD_TYPE=RelWithDebInfo
  dir=$top/build-sanitize
  export ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
else
  "$top/scripts/build.sh" "$top/build"
  dir=$top/build
fi
ctest --test-dir "$dir" --output-on-failure -j"$(nproc)"
