# granudamp's image: one image for both roles, the HTTP server (`serve`, the default command)
# and the cluster worker (`worker ...`); docs/containers.md says how to build, run and upgrade.
#   buildah bud --layers --format docker -f docker/Dockerfile -t granudamp .   (or docker build)
#   podman run --rm granudamp run /opt/granudamp/examples/scenes/quick.json
#   podman run -p 8080:8080 -v granudamp-data:/data -e GRANUDAMP_TOKEN=... granudamp
# Three stages: `runtime` has only the shared libraries the binary links
# (docker/runtime-packages.txt, checked against the binary by ldd in the build stage), runs as
# the unprivileged user `granudamp` with the store on the volume /data; `build` has the
# toolchain and compiles the one binary; the last stage (the default target) is `runtime` with
# that binary, the schemas and the examples. docker/Dockerfile.prebuilt puts a binary built
# outside (the test suite's, on the same Debian 12) on the `runtime` stage instead.
#
# Caches (RUN --mount=type=cache, BuildKit and buildah alike): apt's lists and downloads, and
# ccache. The build args CCACHE_DIR/CCACHE_BASEDIR/CCACHE_MAXSIZE and SOURCE_DIR let a build
# use the host's own ccache instead (scripts/container-test.sh does: the image then compiles
# from the suite's cache); by default the cache mount is used.
ARG BASE_IMAGE=debian:12

FROM ${BASE_IMAGE} AS runtime
COPY docker/runtime-packages.txt /tmp/runtime-packages
RUN --mount=type=cache,id=granudamp-apt-lists,target=/var/lib/apt/lists \
    --mount=type=cache,id=granudamp-apt-archives,target=/var/cache/apt/archives \
    rm -f /etc/apt/apt.conf.d/docker-clean \
 && echo 'Binary::apt::APT::Keep-Downloaded-Packages "true";' >/etc/apt/apt.conf.d/90keep-downloads \
 && apt_install() { DEBIAN_FRONTEND=noninteractive xargs apt-get install -y -qq --no-install-recommends \
                         </tmp/runtime-packages >/dev/null; } \
 && { apt_install 2>/dev/null || { apt-get update -qq && apt_install; }; } \
 && rm -f /tmp/runtime-packages /etc/apt/apt.conf.d/90keep-downloads \
 && useradd --system --uid 10001 --user-group --home-dir /data --no-create-home granudamp \
 && mkdir -p /data && chown granudamp:granudamp /data
# After the install, so that a new commit (REVISION) does not install the packages again.
ARG VERSION=unknown
ARG REVISION=unknown
ARG SOURCE=unknown
LABEL org.opencontainers.image.title="granudamp" \
      org.opencontainers.image.description="DEM simulation of granular dampers for railway traction rods: HTTP server and cluster worker" \
      org.opencontainers.image.version="${VERSION}" \
      org.opencontainers.image.revision="${REVISION}" \
      org.opencontainers.image.source="${SOURCE}"
ENV GRANUDAMP_SCHEMA_DIR=/opt/granudamp/schemas \
    GRANUDAMP_DB=/data/granudamp.sqlite \
    PATH=/opt/granudamp/bin:/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin
USER granudamp
WORKDIR /data
VOLUME /data
EXPOSE 8080
HEALTHCHECK --interval=30s --timeout=5s --start-period=10s --retries=3 \
  CMD ["/opt/granudamp/bin/healthcheck.sh"]
ENTRYPOINT ["/opt/granudamp/bin/entrypoint.sh"]
CMD ["serve", "--host", "0.0.0.0", "--port", "8080"]

FROM ${BASE_IMAGE} AS build
ARG SOURCE_DIR=/src
ARG CCACHE_DIR=/var/cache/granudamp-ccache
ARG CCACHE_BASEDIR=${SOURCE_DIR}
ARG CCACHE_MAXSIZE=2G
# apt keeps its downloads in the cache mount (Debian's images delete them after each install).
RUN rm -f /etc/apt/apt.conf.d/docker-clean \
 && echo 'Binary::apt::APT::Keep-Downloaded-Packages "true";' >/etc/apt/apt.conf.d/90keep-downloads
WORKDIR ${SOURCE_DIR}
COPY scripts/install-deps.sh scripts/
RUN --mount=type=cache,id=granudamp-apt-lists,target=/var/lib/apt/lists \
    --mount=type=cache,id=granudamp-apt-archives,target=/var/cache/apt/archives \
    scripts/install-deps.sh --build
COPY . .
RUN --mount=type=cache,id=granudamp-ccache,target=/var/cache/granudamp-ccache \
    export CCACHE_STATSLOG=/tmp/ccache-calls \
 && cmake -S . -B build-image -DCMAKE_BUILD_TYPE=Release >/dev/null \
 && cmake --build build-image -j"$(nproc)" --target granudamp \
 && mkdir -p /out/bin \
 && cp build-image/app/granudamp docker/entrypoint.sh docker/healthcheck.sh /out/bin/ \
 && strip /out/bin/granudamp \
 && cp -r schemas examples /out/ \
 && { docker/runtime-packages.sh /out/bin/granudamp | diff docker/runtime-packages.txt - \
      || { echo "docker/runtime-packages.txt differs from the libraries the binary links (above)"; exit 1; }; } \
 && echo "ccache calls of this build: $(sort /tmp/ccache-calls | uniq -c | tr -s ' \n' ' ')" \
 && rm -f /tmp/ccache-calls

FROM runtime
COPY --from=build /out/ /opt/granudamp/
