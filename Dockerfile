# beamopt: the service in a container. Multi-stage: build with the Rust toolchain, run on a slim
# Debian as a non-root user, the SQLite database on a volume.
#   docker build -t beamopt .
#   docker run -p 8080:8080 -v beamopt-data:/data beamopt
FROM rust:1-bookworm AS build
WORKDIR /src
COPY Cargo.toml Cargo.lock ./
COPY src src
COPY migrations migrations
COPY examples examples
COPY benches benches
RUN cargo build --release --locked --bin beamopt

FROM debian:bookworm-slim
RUN apt-get update && apt-get install -y --no-install-recommends ca-certificates curl \
    && rm -rf /var/lib/apt/lists/* \
    && useradd --system --uid 10001 --home /data beamopt \
    && mkdir -p /data && chown beamopt /data
COPY --from=build /src/target/release/beamopt /usr/local/bin/beamopt
USER beamopt
WORKDIR /data
VOLUME /data
EXPOSE 8080
ENV BEAMOPT_BIND=0.0.0.0:8080 DATABASE_URL=sqlite:///data/beamopt.db
HEALTHCHECK --interval=10s --timeout=3s --start-period=5s CMD curl -fsS http://127.0.0.1:8080/healthz || exit 1
# Bound to 0.0.0.0 inside the container: give --tokens FILE (mounted), or --allow-open behind
# your own gateway.
ENTRYPOINT ["beamopt", "serve"]
CMD ["--allow-open"]
