# A coordinator with its SQLite volume, its continuous replica (Litestream) and a scalable
# worker service:
#   WADDINGTON_WORKER_TOKEN=... WADDINGTON_ADMIN_TOKEN=... docker compose up --scale worker=8
# The coordinator and the workers run the one image built by the Dockerfile; Litestream its own.
# tests/it/compose_file.rs checks that the commands below use the binaries' real flags and that
# the replica's services share the coordinator's volume.
services:
  # On a data volume without the study (a new machine), restores it from the replica before the
  # coordinator starts; on one that has it, or with no replica yet, does nothing.
  restore:
    image: litestream/litestream:0.5.17
    command: [restore, -if-db-not-exists, -if-replica-exists, -config, /etc/litestream.yml, /data/waddington.db]
    volumes:
      - waddington-data:/data
      - waddington-replica:/replica
      - ./deploy/litestream.yml:/etc/litestream.yml:ro

  # Copies every change of the coordinator's WAL to the replica within 1 s and runs the WAL's
  # checkpoints (the coordinator runs none: --external-checkpoints). The replica is a volume
  # here; for one that survives the host, use an object store (deploy/litestream.yml says how).
  litestream:
    image: litestream/litestream:0.5.17
    command: [replicate, -config, /etc/litestream.yml]
    volumes:
      - waddington-data:/data
      - waddington-replica:/replica
      - ./deploy/litestream.yml:/etc/litestream.yml:ro
    depends_on:
      restore:
        condition: service_completed_successfully
    restart: unless-stopped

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
      - --external-checkpoints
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
    # Started after Litestream, so stopped before it: the replica gets the last writes.
    depends_on:
      litestream:
        condition: service_started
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
  waddington-replica:
