# The coordinator: one pod (SQLite has one writer) as a StatefulSet, so its volume, holding the
# SQLite file, follows it across restarts and reschedules; Litestream beside it, replicating the
# file continuously to a volume of its own (or an object store) and restoring it onto an empty
# volume before the coordinator starts; and a Service that workers and browsers reach it by.
# Tokens come from the Secret `waddington-tokens` (see secret.example.yaml).
# tests/it/deploy_files.rs checks these commands against the binaries' real flags, and the
# ConfigMap's litestream.yml against deploy/litestream.yml.
apiVersion: v1
kind: Service
metadata:
  name: waddington
  labels: {app: waddington, role: coordinator}
spec:
  selector: {app: waddington, role: coordinator}
  ports:
    - name: http
      port: 8080
      targetPort: http
---
apiVersion: v1
kind: ConfigMap
metadata:
  name: waddington-litestream
data:
  # The text of deploy/litestream.yml.
  litestream.yml: |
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
---
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: waddington-coordinator
spec:
  serviceName: waddington
  replicas: 1
  selector:
    matchLabels: {app: waddington, role: coordinator}
  template:
    metadata:
      labels: {app: waddington, role: coordinator}
    spec:
      # SIGTERM lets in-flight requests finish; the workers' leases get a fresh TTL at start-up.
      terminationGracePeriodSeconds: 30
      initContainers:
        # On a volume without the study (a new volume after losing the old one), restores it
        # from the replica before the coordinator starts; otherwise does nothing.
        - name: restore
          image: litestream/litestream:0.5.17
          args: [restore, -if-db-not-exists, -if-replica-exists, -config, /etc/litestream.yml, /data/waddington.db]
          volumeMounts:
            - name: data
              mountPath: /data
            - name: replica
              mountPath: /replica
            - name: litestream-config
              mountPath: /etc/litestream.yml
              subPath: litestream.yml
        # The continuous replica, a native sidecar (restartPolicy: Always; Kubernetes 1.29 or
        # later): it starts before the coordinator and stops after it, so it copies the last
        # writes. It runs the WAL's checkpoints; the coordinator runs none (--external-checkpoints).
        - name: litestream
          image: litestream/litestream:0.5.17
          restartPolicy: Always
          args: [replicate, -config, /etc/litestream.yml]
          # For an object store (`url: s3://…` in litestream.yml), its credentials:
          # env:
          #   - name: LITESTREAM_ACCESS_KEY_ID
          #     valueFrom: {secretKeyRef: {name: waddington-replica, key: access-key-id}}
          #   - name: LITESTREAM_SECRET_ACCESS_KEY
          #     valueFrom: {secretKeyRef: {name: waddington-replica, key: secret-access-key}}
          resources:
            requests: {cpu: 100m, memory: 128Mi}
          volumeMounts:
            - name: data
              mountPath: /data
            - name: replica
              mountPath: /replica
            - name: litestream-config
              mountPath: /etc/litestream.yml
              subPath: litestream.yml
      containers:
        - name: coordinator
          image: waddington:latest
          args: [serve, --db, /data/waddington.db, --listen, "0.0.0.0:8080", --web-dir, /usr/share/waddington/web, --external-checkpoints]
          env:
            - name: WADDINGTON_WORKER_TOKEN
              valueFrom: {secretKeyRef: {name: waddington-tokens, key: worker-token}}
            - name: WADDINGTON_ADMIN_TOKEN
              valueFrom: {secretKeyRef: {name: waddington-tokens, key: admin-token}}
          ports:
            - name: http
              containerPort: 8080
          readinessProbe:
            httpGet: {path: /healthz, port: http}
            periodSeconds: 10
          livenessProbe:
            httpGet: {path: /healthz, port: http}
            periodSeconds: 20
            failureThreshold: 6
          resources:
            requests: {cpu: "1", memory: 512Mi}
          volumeMounts:
            - name: data
              mountPath: /data
      volumes:
        - name: litestream-config
          configMap: {name: waddington-litestream}
  volumeClaimTemplates:
    - metadata:
        name: data
      spec:
        accessModes: [ReadWriteOnce]
        resources:
          requests:
            # A paper-scale study: 4.8 M episode rows (≈ 1 GB) and its replays (see the README).
            storage: 50Gi
    # The replica's own volume (an object store instead survives losing the cluster's storage:
    # deploy/litestream.yml says how). It holds a snapshot and the changes since, compacted.
    - metadata:
        name: replica
      spec:
        accessModes: [ReadWriteOnce]
        resources:
          requests:
            storage: 50Gi
