# granudamp in a container: builds the project and runs the quick damper by default.
#   docker build -f docker/Dockerfile -t granudamp .
#   docker run --rm granudamp run examples/scenes/quick.json
# (Not exercised by CI: the development machines have no Docker engine.)
FROM debian:12
WORKDIR /granudamp
COPY . .
RUN scripts/install-deps.sh && scripts/build.sh build && rm -rf /var/lib/apt/lists/*
ENTRYPOINT ["/granudamp/build/app/granudamp"]
CMD ["run", "examples/scenes/quick.json"]
