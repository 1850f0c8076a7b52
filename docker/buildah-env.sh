# shellcheck shell=bash disable=SC2034
# Sourced by the container scripts: where buildah and podman keep images, layers and cache mounts.
# Everything lives under one cache directory outside the checkout, kept between runs:
#   $GRANUDAMP_CONTAINER_CACHE (default /var/cache/granudamp-containers)
#     storage/   images and layers (vfs driver: no overlay or fuse needed, no daemon)
#     run/       buildah's and podman's run state
#     tmp/       TMPDIR for builds; buildah keeps RUN --mount=type=cache directories here
# A separate store keeps these images apart from the machine's own podman/buildah images.
container_cache=${GRANUDAMP_CONTAINER_CACHE:-/var/cache/granudamp-containers}
mkdir -p "$container_cache/storage" "$container_cache/run" "$container_cache/tmp"
export TMPDIR=$container_cache/tmp
buildah_storage=(--root "$container_cache/storage" --runroot "$container_cache/run" --storage-driver vfs)
