#!/usr/bin/env bash
# Configures and builds granudamp.
# usage: scripts/build.sh [build-dir] [--target TARGET] [extra cmake args...]
#   --target: build only that target and what it needs (quickstart.sh: granudamp alone)
set -euo pipefail
top=$(cd "$(dirname "$0")/.." && pwd)
dir=${1:-$top/build}; shift || true
target=()
if [ "${1:-}" = "--target" ]; then target=(--target "${2:?--target needs a name}"); shift 2; fi
cmake -S "$top" -B "$dir" -DCMAKE_BUILD_TYPE=Release "$@" >/dev/null
cmake --build "$dir" -j"$(nproc)" "${target[@]}"
