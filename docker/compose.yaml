# One rebarcell server with its SQLite database on a named volume.
#   docker compose -f docker/compose.yaml up --build
services:
  rebarcell:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    ports:
      - "127.0.0.1:8080:8080"
    volumes:
      - rebarcell-data:/var/lib/rebarcell
    stop_signal: SIGTERM
    stop_grace_period: 30s
volumes:
  rebarcell-data:
