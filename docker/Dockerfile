# granudamp in a container: builds the project and runs the quick damper by default.
#   docker build -f docker/Dockerfile -t granudamp .
#   docker run --rm granudamp run examples/scenes/quick.json
#   docker run --rm -p 8080:8080 -v granudamp-data:/data -e GRANUDAMP_TOKEN=... granudamp \
#       serve --db /data/granudamp.sqlite --host 0.0.0.0     # the HTTP API (docs/api.md)
# (Not exercised by CI: the development machines have no Docker engine.)
FROM debian:12
WORKDIR /granudamp
COPY . .
RUN scripts/install-deps.sh && scripts/build.sh build && rm -rf /var/lib/apt/lists/*
EXPOSE 8080
ENTRYPOINT ["/granudamp/build/app/granudamp"]
CMD ["run", "examples/scenes/quick.json"]
