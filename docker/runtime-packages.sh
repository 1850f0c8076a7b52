#!/bin/bash
# Prints the Debian packages that hold the shared libraries BINARY links (ldd), one a line:
# what the runtime stage of docker/Dockerfile installs.
# usage: docker/runtime-packages.sh BINARY
set -euo pipefail
binary=$1
owner() {  # the package of one library file; dpkg may know it under /lib or /usr/lib
  local path real candidate
  path=$1
  real=$(readlink -f "$path")
  for candidate in "$path" "$real" "${real#/usr}" "/usr$path"; do
    if dpkg-query -S "$candidate" 2>/dev/null | head -n1 | cut -d: -f1; then return 0; fi
  done
  echo "runtime-packages: no package holds $path" >&2
  return 1
}
ldd "$binary" | awk '$2 == "=>" && $3 ~ /^\// { print $3 }' | while read -r library; do
  owner "$library"
done | sort -u
