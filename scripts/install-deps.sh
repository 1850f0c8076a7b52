#!/usr/bin/env bash
# Installs the Debian packages granudamp builds and tests with, if any is missing.
# Needs root (apt-get); does nothing when everything is present.
# --build: only what compiling granudamp needs (the build stage of docker/Dockerfile).
# --list (after --build, or alone): print the packages it would make sure of, one a line,
# and install nothing (tests/install_deps_test.py checks the list against what the build
# and the tests use).
set -euo pipefail
packages=(build-essential cmake ccache pkg-config libeigen3-dev libnlopt-dev libnlopt-cxx-dev
          libsqlite3-dev sqlite3 nlohmann-json3-dev libcpp-httplib-dev libgtest-dev libgmock-dev
          libcli11-dev json-schema-test-suite zlib1g-dev libssl-dev)
# The suite alone needs these (the browser and Slurm tests, the paper-figure test's python3,
# the fuzz targets' clang, libFuzzer and OpenMP for clang++ (FuzzBuild: the engine is
# built with OpenMP), the TLS test's openssl), not the image's build stage.
suite_only=(chromium slurm-wlm munge python3 clang libclang-rt-14-dev libomp-dev openssl)
# scripts/container-test.sh builds and runs the image with these (scripts/test.sh --containers).
container_tools=(buildah podman runc debootstrap docker-compose jq curl)
apt_options=()
case "${1:-}" in
  --build) apt_options=(--no-install-recommends) ;;
  *) packages+=("${suite_only[@]}" "${container_tools[@]}") ;;  # ctest ContainerImage: every suite
esac
# The dashboard's browser tests run on node and npm (any packaging of them will do).
[ "${1:-}" = "--build" ] || packages+=(nodejs npm)
if [ "${1:-}" = "--list" ] || [ "${2:-}" = "--list" ]; then
  printf '%s\n' "${packages[@]}"
  exit 0
fi
missing=()
for p in "${packages[@]}"; do
  case "$p" in nodejs | npm) command -v npm >/dev/null && continue ;; esac  # any packaging
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "installing: ${missing[*]}" >&2
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq "${apt_options[@]}" "${missing[@]}" >/dev/null
fi
