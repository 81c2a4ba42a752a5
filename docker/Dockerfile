# bearing-server image: build with the locked dependencies, run from a slim image as non-root.
# Build from the repository root:  docker build -f docker/Dockerfile -t bearing-server .
FROM rust:1.95-slim-bookworm AS build
WORKDIR /src
COPY . .
# The same build CI runs (`cargo build --release --locked`); the proto compiles with protox,
# so no protoc is needed, and the CLI's HTTP client has no TLS, so no OpenSSL either.
RUN cargo build --release --locked --bin bearing-server --bin bearing

FROM debian:bookworm-slim
RUN useradd --system --uid 10001 --no-create-home --shell /usr/sbin/nologin bearing
COPY --from=build /src/target/release/bearing-server /usr/local/bin/bearing-server
COPY --from=build /src/target/release/bearing /usr/local/bin/bearing
USER 10001
# Inside the container the server listens on every interface.
ENV BEARING_LISTEN=0.0.0.0:8080 \
    BEARING_LOG_FORMAT=json
EXPOSE 8080
HEALTHCHECK --interval=10s --timeout=3s --start-period=5s --retries=3 \
    CMD ["bearing", "health", "--server", "http://127.0.0.1:8080", "--timeout-ms", "2000"]
ENTRYPOINT ["bearing-server"]
