#!/usr/bin/env bash
# Makes the local base image `debian:12` from a bare Debian 12 root (debootstrap), for machines
# that build images with buildah but cannot pull them. Does nothing when the image is present.
# usage: docker/make-base-image.sh       (as root; needs buildah and debootstrap)
# The Debian mirror is the first bookworm one in this machine's apt sources (or
# $GRANUDAMP_DEBIAN_MIRROR); the image gets this machine's Debian apt sources, so apt-get inside
# a build reaches what apt-get here reaches. Storage: see docker/buildah-env.sh.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
# shellcheck source=docker/buildah-env.sh
. "$here/buildah-env.sh"

if buildah "${buildah_storage[@]}" inspect --type image debian:12 >/dev/null 2>&1; then
  exit 0
fi

# The URI of the first apt source that serves bookworm from the main archive (not -security).
host_debian_mirror() {
  local f
  for f in /etc/apt/sources.list.d/*.sources; do
    [ -f "$f" ] || continue
    awk 'BEGIN { RS = ""; FS = "\n" }
         /(^|\n)Suites:[^\n]*bookworm( |\n|$)/ && !/Enabled: *no/ {
           for (i = 1; i <= NF; i++) if ($i ~ /^URIs:/) { split($i, u, " "); print u[2]; exit } }' "$f"
  done
  for f in /etc/apt/sources.list /etc/apt/sources.list.d/*.list; do
    [ -f "$f" ] || continue
    awk '$1 == "deb" && $0 ~ / bookworm / { for (i = 2; i <= NF; i++) if ($i ~ /:\/\//) { print $i; exit } }' "$f"
  done
}
mirror=${GRANUDAMP_DEBIAN_MIRROR:-$(host_debian_mirror | head -n1)}
if [ -z "$mirror" ]; then
  echo "make-base-image: no bookworm source in /etc/apt; set GRANUDAMP_DEBIAN_MIRROR" >&2
  exit 1
fi

rootfs=$(mktemp -d "${TMPDIR:-/tmp}/granudamp-rootfs.XXXXXX")
container=""
cleanup() {
  [ -n "$container" ] && buildah "${buildah_storage[@]}" rm "$container" >/dev/null 2>&1
  rm -rf "$rootfs"
}
trap cleanup EXIT

echo "make-base-image: debootstrap bookworm from $mirror" >&2
# debootstrap's downloads are kept beside the image store: a new store (another storage
# driver, a pruned cache) makes the base image again without downloading it again.
mkdir -p "$container_cache/debootstrap"
debootstrap --variant=minbase --cache-dir="$container_cache/debootstrap" bookworm "$rootfs" "$mirror" \
  >"$rootfs.log" 2>&1 || {
  tail -n 20 "$rootfs.log" >&2
  exit 1
}
rm -f "$rootfs.log"
# This machine's Debian sources (with updates and security) replace debootstrap's one line.
if [ -f /etc/apt/sources.list.d/debian.sources ]; then
  cp /etc/apt/sources.list.d/debian.sources "$rootfs/etc/apt/sources.list.d/"
  rm -f "$rootfs/etc/apt/sources.list"
fi
rm -rf "$rootfs"/var/cache/apt/archives/*.deb "$rootfs"/var/lib/apt/lists/* "$rootfs"/tmp/*

container=$(buildah "${buildah_storage[@]}" from scratch)
mnt=$(buildah "${buildah_storage[@]}" mount "$container")
tar -C "$rootfs" -cf - . | tar -C "$mnt" -xpf -
buildah "${buildah_storage[@]}" umount "$container" >/dev/null
buildah "${buildah_storage[@]}" config --os linux --arch "$(dpkg --print-architecture)" \
  --env PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin --cmd /bin/bash \
  --label org.opencontainers.image.description="Debian 12 minbase from debootstrap" "$container"
buildah "${buildah_storage[@]}" commit --quiet "$container" debian:12 >/dev/null
echo "make-base-image: committed debian:12" >&2
