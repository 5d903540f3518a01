# rebarcell server image: Debian bookworm, built with the same ./run as a developer machine.
# Build from the repository root:  docker build -f docker/Dockerfile -t rebarcell .
FROM debian:bookworm AS build
WORKDIR /src
COPY . .
RUN ./run setup && ./run build

FROM debian:bookworm
RUN apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
      libsqlite3-0 libboost-system1.74.0 libfcl0.7 libccd2 libompl16 ca-certificates \
    && rm -rf /var/lib/apt/lists/*
COPY --from=build /src/build/bin/ /opt/rebarcell/bin/
COPY --from=build /src/web/ /opt/rebarcell/web/
COPY --from=build /src/cells/ /opt/rebarcell/cells/
VOLUME /var/lib/rebarcell
EXPOSE 8080
ENTRYPOINT ["/opt/rebarcell/bin/rebarcell-server", "--db", "/var/lib/rebarcell/rebarcell.db", \
            "--port", "8080", "--web", "/opt/rebarcell/web"]
