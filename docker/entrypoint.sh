#!/bin/sh
# The image's entrypoint: granudamp with the container's arguments, as PID 1 (exec), so that
# SIGTERM from `docker stop` reaches granudamp, which stops cleanly and exits 0.
# GRANUDAMP_TOKEN_FILE (a Docker/Compose secret, e.g. /run/secrets/granudamp_token) supplies
# the bearer token when GRANUDAMP_TOKEN is not set; its trailing newline is dropped.
set -eu
if [ -z "${GRANUDAMP_TOKEN:-}" ] && [ -n "${GRANUDAMP_TOKEN_FILE:-}" ]; then
  if [ ! -r "$GRANUDAMP_TOKEN_FILE" ]; then
    echo "granudamp: GRANUDAMP_TOKEN_FILE=$GRANUDAMP_TOKEN_FILE cannot be read" >&2
    exit 2
  fi
  GRANUDAMP_TOKEN=$(cat "$GRANUDAMP_TOKEN_FILE")
  export GRANUDAMP_TOKEN
fi
exec /opt/granudamp/bin/granudamp "$@"
