# A coordinator with its SQLite volume and a scalable worker service:
#   WADDINGTON_WORKER_TOKEN=... WADDINGTON_ADMIN_TOKEN=... docker compose up --scale worker=8
# Both services run the one image built by the Dockerfile. tests/compose_file.rs checks that the
# commands below use the binary's real flags.
services:
  coordinator:
    build: .
    image: waddington:latest
    command:
      - serve
      - --db
      - /data/waddington.db
      - --listen
      - 0.0.0.0:8080
      - --web-dir
      - /usr/share/waddington/web
    environment:
      WADDINGTON_WORKER_TOKEN: ${WADDINGTON_WORKER_TOKEN:?set WADDINGTON_WORKER_TOKEN}
      WADDINGTON_ADMIN_TOKEN: ${WADDINGTON_ADMIN_TOKEN:?set WADDINGTON_ADMIN_TOKEN}
    ports:
      - "8080:8080"
    volumes:
      - waddington-data:/data
    healthcheck:
      test: ["CMD", "curl", "-fsS", "http://127.0.0.1:8080/healthz"]
      interval: 10s
      timeout: 3s
      retries: 5
    restart: unless-stopped

  worker:
    image: waddington:latest
    command:
      - work
      - --server
      - http://coordinator:8080
      - --slots
      - "1"
    environment:
      WADDINGTON_WORKER_TOKEN: ${WADDINGTON_WORKER_TOKEN:?set WADDINGTON_WORKER_TOKEN}
    depends_on:
      coordinator:
        condition: service_healthy
    restart: unless-stopped

volumes:
  waddington-data:
