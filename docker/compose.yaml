# granudamp's HTTP server with Docker Compose or podman-compose (docs/containers.md).
#   umask 022; openssl rand -hex 32 >docker/granudamp_token   # the bearer token (not in git)
#   docker compose -f docker/compose.yaml up -d --build
#   curl -H "Authorization: Bearer $(cat docker/granudamp_token)" http://127.0.0.1:8080/v1/sweeps
# The store is the named volume granudamp-data (/data/granudamp.sqlite in the container);
# `docker compose stop` sends SIGTERM: running jobs go back to the queue and the next start
# resumes them. The secret is a bind mount: the image's user (uid 10001) must be able to read it.
services:
  server:
    image: granudamp:latest
    build:
      context: ..
      dockerfile: docker/Dockerfile
    command: ["serve", "--host", "0.0.0.0", "--port", "8080", "--threads-per-job", "1"]
    ports:
      - "127.0.0.1:8080:8080"
    volumes:
      - granudamp-data:/data
    environment:
      GRANUDAMP_TOKEN_FILE: /run/secrets/granudamp_token
    secrets:
      - granudamp_token
    stop_signal: SIGTERM
    stop_grace_period: 30s
    restart: unless-stopped

volumes:
  granudamp-data: {}

secrets:
  granudamp_token:
    file: ./granudamp_token
