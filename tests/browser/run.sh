#!/usr/bin/env bash
# Runs the dashboard's browser tests (dashboard.test.js) against BINARY: installs
# playwright-core from the committed package-lock.json when it is missing or stale (it
# downloads no browser: the tests drive Debian's chromium), then node's test runner.
# usage: tests/browser/run.sh BINARY [SCREENSHOT_DIR]
#        tests/browser/run.sh --bench BINARY [LOADS]   (bench.js: 10,000 jobs listed and plotted)
#        tests/browser/run.sh --load BINARY   (store_under_load.test.js alone: its "[ figures ]"
#                                              line is the workers' slowdown, docs/dashboard.md)
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
bench=false
tests=(dashboard.test.js store_under_load.test.js)
if [ "${1:-}" = "--bench" ]; then bench=true; shift; fi
if [ "${1:-}" = "--load" ]; then tests=(store_under_load.test.js); shift; fi
binary=$(realpath "$1")
cd "$here"
if [ ! -f node_modules/.package-lock.json ] || [ package-lock.json -nt node_modules/.package-lock.json ]; then
  PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD=1 npm ci --no-audit --no-fund --loglevel=error
fi
if $bench; then GRANUDAMP_BINARY=$binary exec node bench.js "${2:-5}"; fi
GRANUDAMP_BINARY=$binary GRANUDAMP_SCREENSHOTS=${2:-} exec node --test "${tests[@]}"
