#!/bin/bash
# The image's HEALTHCHECK: healthy when GET /v1/health on the server's port (GRANUDAMP_PORT,
# default 8080, the image's default command) answers 200 within 4 s. Uses bash's /dev/tcp, so
# the image needs no HTTP client.
set -eu
port=${GRANUDAMP_PORT:-8080}
exec 3<>"/dev/tcp/127.0.0.1/$port"
printf 'GET /v1/health HTTP/1.0\r\nHost: 127.0.0.1\r\n\r\n' >&3
read -r -t 4 status_line <&3
case $status_line in
  "HTTP/1."[01]" 200 "*) exit 0 ;;
  *) echo "GET /v1/health: ${status_line:-no answer}" >&2; exit 1 ;;
esac
