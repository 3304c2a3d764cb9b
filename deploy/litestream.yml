# Litestream, the coordinator's continuous replica: docker-compose.yml mounts this file at
# /etc/litestream.yml and deploy/k8s/coordinator.yaml holds the same text in its ConfigMap
# (tests/it/deploy_files.rs checks both, and tests/it/backup.rs replicates a real sweep with it).
# Litestream copies each change of the coordinator's WAL to the replica within `sync-interval`
# and runs the WAL's checkpoints itself, so the coordinator runs with --external-checkpoints.
# Restore on a new machine: litestream restore -config /etc/litestream.yml /data/waddington.db
# (or, without this file: litestream restore -o waddington.db file:///replica/waddington),
# then `waddington serve` on it. How and what it costs: docs/deploy.md, "A continuous replica".
dbs:
  - path: /data/waddington.db
    replica:
      # A directory on a volume of its own (another disk, or a network file system).
      type: file
      path: /replica/waddington
      # At most this much of the study (the rows acknowledged since) is lost with the machine.
      sync-interval: 1s
      # An object store instead: replace the two lines above `sync-interval` with
      #   url: s3://BUCKET/waddington
      # and give Litestream LITESTREAM_ACCESS_KEY_ID and LITESTREAM_SECRET_ACCESS_KEY in its
      # environment (S3-compatible stores also take `endpoint:`; see litestream.io/guides).
