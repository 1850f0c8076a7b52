#!/usr/bin/env bash
# Installs the Debian packages granudamp builds and tests with, if any is missing.
# Needs root (apt-get); does nothing when everything is present.
set -euo pipefail
packages=(build-essential cmake ccache pkg-config libeigen3-dev libnlopt-dev libnlopt-cxx-dev
          libsqlite3-dev sqlite3 nlohmann-json3-dev libcpp-httplib-dev libgtest-dev libgmock-dev
          libcli11-dev json-schema-test-suite zlib1g-dev)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "installing: ${missing[*]}" >&2
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq "${missing[@]}" >/dev/null
fi
