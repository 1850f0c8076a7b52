# shellcheck shell=bash disable=SC2034
# Sourced by the container scripts: where buildah and podman keep images, layers and cache mounts.
# Everything lives under one cache directory outside the checkout, kept between runs:
#   $GRANUDAMP_CONTAINER_CACHE (default /var/cache/granudamp-containers)
#     storage-overlay/ or storage-vfs/   images and layers (no daemon)
#     run/       buildah's and podman's run state
#     tmp/       TMPDIR for builds; buildah keeps RUN --mount=type=cache directories here
# A separate store keeps these images apart from the machine's own podman/buildah images.
#
# The storage driver: the kernel's overlay where this machine can mount it (a layer is then
# the files that step changed), else vfs, which copies the whole root for every layer and
# container (a build step of the compile stage then copies ~1 GB; measured in
# docs/containers.md). GRANUDAMP_CONTAINER_DRIVER=vfs|overlay overrides the probe. The two
# drivers cannot share a store, hence a directory each.
container_cache=${GRANUDAMP_CONTAINER_CACHE:-/var/cache/granudamp-containers}
mkdir -p "$container_cache/run" "$container_cache/tmp"
export TMPDIR=$container_cache/tmp
overlay_mounts() {
  local probe
  probe=$(mktemp -d "$container_cache/tmp/overlay-probe.XXXXXX")
  mkdir "$probe/lower" "$probe/upper" "$probe/work" "$probe/merged"
  unshare --mount sh -c "mount -t overlay overlay -o lowerdir=$probe/lower,upperdir=$probe/upper,workdir=$probe/work $probe/merged" \
    2>/dev/null
  local ok=$?
  rm -rf "$probe"
  return $ok
}
if [ -z "${GRANUDAMP_CONTAINER_DRIVER:-}" ]; then
  if overlay_mounts; then GRANUDAMP_CONTAINER_DRIVER=overlay; else GRANUDAMP_CONTAINER_DRIVER=vfs; fi
fi
container_storage=$container_cache/storage-$GRANUDAMP_CONTAINER_DRIVER
mkdir -p "$container_storage"
buildah_storage=(--root "$container_storage" --runroot "$container_cache/run-$GRANUDAMP_CONTAINER_DRIVER"
                 --storage-driver "$GRANUDAMP_CONTAINER_DRIVER")
