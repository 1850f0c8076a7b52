#!/usr/bin/env bash
# The container test (ctest ContainerImage): builds the image with buildah and runs it with
# podman, as root, with no daemon (chroot isolation; overlay storage where the kernel mounts
# it, else vfs: docker/buildah-env.sh):
#   1. the local base image debian:12 from debootstrap, made once (docker/make-base-image.sh);
#   2. the image, one of two ways (GRANUDAMP_CONTAINER_IMAGE):
#        prebuilt (default): the `runtime` stage of docker/Dockerfile with BINARY, the suite's
#          own build on this same Debian 12, put in by docker/Dockerfile.prebuilt: the suite
#          compiles once, and the runtime stage's layers are cached between runs;
#        source (scripts/test.sh --containers): docker/Dockerfile's default target, which
#          compiles from source in its build stage, on the host's ccache;
#   3. the image is slim: no compiler, runs as the user granudamp, labels and HEALTHCHECK set;
#   4. `granudamp run` of a closed-form scene inside the container, checked against the closed form;
#   5. the worker role: `granudamp worker --manifest ... --task 0` (what a Slurm array task
#      runs, docs/cluster.md) on a task file of the bare link, its result file checked against
#      the closed form;
#   6. `serve` in the container (host network, 127.0.0.1, a port the kernel picks, the store on a
#      host directory as /data): /v1/health, the HEALTHCHECK command, a small sweep of the bare
#      link checked against its closed form, then SIGTERM: exit 0 and the store intact;
#   0. docker/compose.yaml against the Compose specification (docker-compose config), first:
#      it needs no container runtime.
# usage: scripts/container-test.sh BINARY     (ctest passes the granudamp it built)
# Exit 0: passed; 77: skipped (GRANUDAMP_CONTAINER_TEST=0, not root, buildah/podman missing, no
# mount namespaces, podman cannot start a container), saying why.
# Caches (kept between runs): $GRANUDAMP_CONTAINER_CACHE, default /var/cache/granudamp-containers
# (docker/buildah-env.sh). Each step prints its wall time; docs/containers.md has the figures.
set -euo pipefail
top=$(cd "$(dirname "$0")/.." && pwd)
skip() {
  echo "container-test: SKIPPED: $*"
  exit 77
}
fail() {
  echo "container-test: FAILED: $*" >&2
  exit 1
}
[ "${GRANUDAMP_CONTAINER_TEST:-1}" != 0 ] || skip "GRANUDAMP_CONTAINER_TEST=0"
mode=${GRANUDAMP_CONTAINER_IMAGE:-prebuilt}
case "$mode" in
  prebuilt)
    binary=${1:-}
    [ -x "$binary" ] || fail "usage: scripts/container-test.sh BINARY (the granudamp to put in the image)"
    binary=$(realpath "$binary")
    # scripts/test.sh --sanitize: its libraries (libasan, libubsan) are not the runtime's.
    # (ldd's list is read whole first: under pipefail, grep -q quitting at the first
    # match would fail the pipeline with ldd's SIGPIPE and the test would not skip.)
    libraries=$(ldd "$binary")
    if grep -q 'libasan\|libubsan' <<<"$libraries"; then
      skip "$binary is a sanitizer build; the image takes a release build"
    fi ;;
  source) ;;
  *) fail "GRANUDAMP_CONTAINER_IMAGE=$mode (accepted: prebuilt, source)" ;;
esac
[ "$(id -u)" -eq 0 ] || skip "needs root (buildah and podman run here as root, without a daemon)"
for tool in buildah podman runc debootstrap docker-compose jq curl sqlite3; do
  command -v "$tool" >/dev/null || skip "$tool is not installed (scripts/install-deps.sh installs it)"
done
unshare --mount true 2>/dev/null || skip "this machine cannot make mount namespaces (buildah needs them)"

# shellcheck source=docker/buildah-env.sh
. "$top/docker/buildah-env.sh"
# One run at a time per cache: two suites on one machine take turns here.
exec 9>"$container_cache/lock"
flock 9

step_started=0
step() {
  local now
  now=$(date +%s)
  [ "$step_started" -eq 0 ] || echo "container-test:   ($((now - step_started)) s)"
  step_started=$now
  echo "container-test: $*"
}

image=localhost/granudamp:test
name=granudamp-test-$$
work=$(mktemp -d /tmp/granudamp-container-test.XXXXXX)
cleanup() {
  podman "${buildah_storage[@]}" rm --force --time 0 "$name" >/dev/null 2>&1 || true
  rm -rf "$work"
}
trap cleanup EXIT

step "docker/compose.yaml against the Compose specification"
docker-compose -f "$top/docker/compose.yaml" config --quiet || fail "docker/compose.yaml is not valid Compose"

step "base image debian:12 (debootstrap, once per cache)"
"$top/docker/make-base-image.sh"

# Can podman start a container here at all? (In some CI containers the runtime may not set the
# rlimits podman asks for: "crun: setrlimit ... Operation not permitted".) Probed on the base
# image before the long build, and skipped with the runtime's own words if not.
# How containers run here: host network (tests talk to 127.0.0.1 only); runc, which works with
# the hybrid cgroup layout of CI containers (crun refuses it); explicit rlimits no higher than
# this shell's (podman's default raises RLIMIT_NOFILE, refused without CAP_SYS_RESOURCE; the
# host's own nproc is refused too, so 8192); the HEALTHCHECK run by hand below (podman would
# schedule it with systemd timers).
podman_run=(podman "${buildah_storage[@]}" --runtime runc run --network host --no-healthcheck
            --ulimit "nofile=$(ulimit -Sn):$(ulimit -Hn)" --ulimit nproc=8192:8192)
if ! probe=$("${podman_run[@]}" --rm debian:12 /bin/true 2>&1); then
  skip "podman cannot start a container on this machine: $(echo "$probe" | tail -n 1)"
fi

step "building $image ($mode, storage driver $GRANUDAMP_CONTAINER_DRIVER)"
version=$(sed -n 's/^project(granudamp VERSION \([0-9.]*\).*/\1/p' "$top/CMakeLists.txt")
revision=$(git -C "$top" rev-parse HEAD 2>/dev/null || echo unknown)
source_url=$(git -C "$top" remote get-url origin 2>/dev/null || echo unknown)
# The labels also as --label: buildah 1.28 takes a cached LABEL layer whose ${REVISION} had
# another value (the image then names an older commit); --label is applied after the steps.
label_args=(--build-arg "VERSION=$version" --build-arg "REVISION=$revision" --build-arg "SOURCE=$source_url"
            --label "org.opencontainers.image.version=$version"
            --label "org.opencontainers.image.revision=$revision"
            --label "org.opencontainers.image.source=$source_url")
# bud CONTEXT ARGS...: one buildah build, its output in build.log (the last lines on failure).
bud() {
  local context=$1
  shift
  buildah "${buildah_storage[@]}" bud --isolation chroot --layers --format docker --pull=never \
    "$@" "$context" >>"$work/build.log" 2>&1 || {
    tail -n 40 "$work/build.log" >&2
    fail "buildah bud $* $context (log above)"
  }
}
from_source=(--ignorefile "$top/docker/Dockerfile.dockerignore" -f "$top/docker/Dockerfile" "${label_args[@]}")
if [ -n "${GRANUDAMP_CONTAINER_TEST_REUSE_IMAGE:-}" ] &&
  podman "${buildah_storage[@]}" image exists "$image"; then
  echo "container-test:   GRANUDAMP_CONTAINER_TEST_REUSE_IMAGE: testing the image built before"
  revision=$(podman "${buildah_storage[@]}" image inspect --format \
    '{{index .Config.Labels "org.opencontainers.image.revision"}}' "$image")
else
  # Working containers a killed build left behind.
  buildah "${buildah_storage[@]}" rm --all >/dev/null
  if [ "$mode" = prebuilt ]; then
    # The binary must need no library the runtime stage lacks.
    "$top/docker/runtime-packages.sh" "$binary" | diff "$top/docker/runtime-packages.txt" - ||
      fail "$binary links libraries of other packages than docker/runtime-packages.txt (diff above)"
    mkdir -p "$work/prebuilt/bin"
    cp "$binary" "$top/docker/entrypoint.sh" "$top/docker/healthcheck.sh" "$work/prebuilt/bin/"
    strip "$work/prebuilt/bin/granudamp"
    cp -r "$top/schemas" "$top/examples" "$work/prebuilt/"
    bud "$top" "${from_source[@]}" --target runtime -t localhost/granudamp-runtime:test
    bud "$work/prebuilt" -f "$top/docker/Dockerfile.prebuilt" "${label_args[@]}" \
      --build-arg RUNTIME_IMAGE=localhost/granudamp-runtime:test -t "$image"
  else
    # The build stage compiles at the checkout's own path with the host's ccache directory and
    # settings, so its compiler calls are the suite's build's and hit its cache.
    ccache_dir=$(ccache -k cache_dir)
    mkdir -p "$ccache_dir"
    from_source+=(--build-arg "SOURCE_DIR=$top" --build-arg "CCACHE_DIR=$ccache_dir"
                  --build-arg "CCACHE_BASEDIR=$(ccache -k base_dir)"
                  --build-arg "CCACHE_MAXSIZE=$(ccache -k max_size)" --volume "$ccache_dir:$ccache_dir")
    # The build stage is tagged too, so that pruning keeps its layers for the next build.
    bud "$top" "${from_source[@]}" --target build -t localhost/granudamp-build:test
    bud "$top" "${from_source[@]}" -t "$image"
    sed -n 's/^ccache calls of this build:/container-test:   ccache:/p' "$work/build.log"
  fi
  podman "${buildah_storage[@]}" image prune --force >/dev/null
fi

step "checking the image"
size=$(podman "${buildah_storage[@]}" image inspect --format '{{.Size}}' "$image")
echo "container-test:   image size $((size / 1000000)) MB"
[ "$(podman "${buildah_storage[@]}" image inspect --format '{{.Config.User}}' "$image")" = granudamp ] ||
  fail "the image does not run as the user granudamp"
label() {
  podman "${buildah_storage[@]}" image inspect --format "{{index .Config.Labels \"org.opencontainers.image.$1\"}}" "$image"
}
[ "$(label version)" = "$version" ] || fail "label version is '$(label version)', not $version"
[ "$(label revision)" = "$revision" ] || fail "label revision is '$(label revision)', not $revision"
podman "${buildah_storage[@]}" image inspect --format '{{.HealthCheck.Test}}' "$image" | grep -q healthcheck.sh ||
  fail "the image has no HEALTHCHECK"
run_in_image() { "${podman_run[@]}" --rm "$@"; }
# shellcheck disable=SC2016  # $t expands inside the container
run_in_image --entrypoint /bin/sh "$image" -c 'for t in cc c++ g++ cmake; do command -v $t && exit 1; done; exit 0' ||
  fail "the runtime image holds a compiler or cmake (or /bin/sh did not run)"

step "granudamp run: a lead sphere hits a steel plane at 0.5 m/s, restitution 0.5"
run_in_image "$image" run /opt/granudamp/examples/scenes/particles-hertz-sphere-wall.json \
  >"$work/run.json" 2>"$work/run.log" || { cat "$work/run.log" >&2; fail "granudamp run in the container"; }
# Closed form: rebound speed = restitution x impact speed = 0.25 m/s; the scene asks for 1 %.
jq -e '.particles[0].velocity_m_s[2] as $v | ($v - 0.25 | fabs) <= 0.01 * 0.25' "$work/run.json" >/dev/null ||
  fail "rebound speed $(jq '.particles[0].velocity_m_s[2]' "$work/run.json") m/s, closed form 0.25 m/s +- 1 %"

# Closed form of the base-excited bare link (m 18 kg, k 3.76e7 N/m, c 4800 Ns/m; docs/scenes.md):
# T = sqrt((k^2 + (c w)^2) / ((k - m w^2)^2 + (c w)^2)), in dB 20 log10 T. Both sides evaluate
# it in doubles: 1e-6 dB.
closed_dB='def closed_dB(f): (2 * 3.141592653589793 * f) as $w | (18.0 * $w * $w) as $mw2
  | (4800.0 * $w) as $cw
  | ((3.76e7 * 3.76e7 + $cw * $cw) / ((3.76e7 - $mw2) * (3.76e7 - $mw2) + $cw * $cw)) | log10 * 10;'

step "the worker role: granudamp worker runs a Slurm array task's file (bare link, 230 Hz)"
mkdir -p "$work/spool/arrays"
jq -n '{kind: "run", job_id: 1, settle_key: "", threads: 1, share_settled_beds: false,
        scene_json: ({kind: "damper", granules: {count: 0, restitution: 0.04},
                      link: {mass_kg: 18.0, stiffness_N_per_m: 3.76e7, damping_Ns_per_m: 4800.0},
                      excitation: {frequency_Hz: 230, acceleration_m_s2: 1.0}} | tojson),
        result_file: "/spool/results/job-1.json", progress_file: "/spool/progress/job-1",
        bed_file: "/spool/beds/none.bed"}' >"$work/spool/task-1.json"
mkdir -p "$work/spool/results" "$work/spool/progress" "$work/spool/beds"
echo /spool/task-1.json >"$work/spool/arrays/a.tasks"
chown -R 10001:10001 "$work/spool"
run_in_image -v "$work/spool:/spool" "$image" worker --manifest /spool/arrays/a.tasks --task 0 \
  2>"$work/worker.log" || { cat "$work/worker.log" >&2; fail "granudamp worker in the container"; }
jq -e "$closed_dB"' .job_id == 1 and (.scalars.transmissibility_dB - closed_dB(230) | fabs) <= 1e-6' \
  "$work/spool/results/job-1.json" >/dev/null ||
  fail "the worker's result differs from the closed form: $(head -c 400 "$work/spool/results/job-1.json")"

step "serve in the container, the store on a host directory as /data"
mkdir -p "$work/data"
chown 10001:10001 "$work/data"
token=container-test-token-$$
"${podman_run[@]}" --detach --name "$name" -v "$work/data:/data" \
  -e GRANUDAMP_TOKEN="$token" "$image" serve --host 127.0.0.1 --port 0 --workers 2 >/dev/null
port=""
for _ in $(seq 100); do
  port=$(podman "${buildah_storage[@]}" logs "$name" 2>/dev/null | sed -n 's|.*serving http://127.0.0.1:\([0-9]*\).*|\1|p')
  [ -n "$port" ] && break
  sleep 0.1
done
[ -n "$port" ] || { podman "${buildah_storage[@]}" logs "$name" >&2; fail "serve printed no address"; }
api="http://127.0.0.1:$port"
[ "$(curl -sf "$api/v1/health" | jq -r .status)" = ok ] || fail "GET /v1/health is not ok"
podman "${buildah_storage[@]}" exec -e GRANUDAMP_PORT="$port" "$name" /opt/granudamp/bin/healthcheck.sh ||
  fail "the image's HEALTHCHECK command failed on a serving container"
[ "$(curl -s -o /dev/null -w '%{http_code}' "$api/v1/sweeps")" = 401 ] || fail "a request without the token was not refused"

step "a sweep of the bare link over loopback: 3 frequencies"
cat >"$work/sweep.json" <<'EOF'
{"name": "container bare link",
 "scene": {"kind": "damper", "granules": {"count": 0, "restitution": 0.04},
           "link": {"mass_kg": 18.0, "stiffness_N_per_m": 3.76e7, "damping_Ns_per_m": 4800.0},
           "excitation": {"frequency_Hz": 230, "acceleration_m_s2": 1.0}},
 "axes": [{"path": "excitation.frequency_Hz", "values": [80, 230, 315]}]}
EOF
auth=(-H "Authorization: Bearer $token")
sweep=$(curl -sf "${auth[@]}" -H "Content-Type: application/json" --data @"$work/sweep.json" "$api/v1/sweeps" | jq -r .id)
status=""
for _ in $(seq 300); do
  status=$(curl -sf "${auth[@]}" "$api/v1/sweeps/$sweep" | jq -r .status)
  [ "$status" = succeeded ] && break
  sleep 0.2
done
[ "$status" = succeeded ] || fail "sweep $sweep is '$status' after 60 s"
curl -sf "${auth[@]}" "$api/v1/results?sweep=$sweep&format=json" >"$work/results.json"
jq -e "$closed_dB"'
  (if type == "array" then . else (.results // .rows // .items) end) as $rows
  | ($rows | length) == 3
    and all($rows[]; (.transmissibility_dB - closed_dB(.excitation_frequency_Hz) | fabs) <= 1e-6)' \
  "$work/results.json" >/dev/null || fail "bare-link transmissibilities differ from the closed form: $(cat "$work/results.json")"

step "SIGTERM: exit 0, the store intact on the volume"
podman "${buildah_storage[@]}" kill --signal TERM "$name" >/dev/null
exit_code=$(timeout 60 podman "${buildah_storage[@]}" wait "$name")
[ "$exit_code" = 0 ] || { podman "${buildah_storage[@]}" logs "$name" >&2; fail "serve exited $exit_code on SIGTERM"; }
store=$work/data/granudamp.sqlite
[ "$(stat -c %u "$store")" = 10001 ] || fail "the store was not written by the image's user"
[ "$(sqlite3 "$store" 'PRAGMA integrity_check')" = ok ] || fail "PRAGMA integrity_check of the store"
[ "$(sqlite3 "$store" "select count(*) from jobs where sweep_id = $sweep and status = 'succeeded'")" = 3 ] ||
  fail "the store does not hold the sweep's 3 succeeded jobs"

step "passed"
