# The rescue-sim binary and the repository's studies and maps, for the Indexed Job.
#   docker build -f deploy/kubernetes/Dockerfile -t rescue-sim:latest .
FROM rust:1.95-bookworm AS build
WORKDIR /src
COPY . .
RUN cargo build --release --locked

FROM debian:bookworm-slim
COPY --from=build /src/target/release/rescue-sim /usr/local/bin/rescue-sim
COPY --from=build /src/studies /work/studies
COPY --from=build /src/maps /work/maps
WORKDIR /work
ENTRYPOINT ["rescue-sim"]
