# The coordinator: one pod (SQLite has one writer) as a StatefulSet, so its volume, holding the
# SQLite file, follows it across restarts and reschedules; and a Service that workers and
# browsers reach it by. Tokens come from the Secret `waddington-tokens` (see secret.example.yaml).
# tests/it/deploy_files.rs checks these commands against the binary's real flags.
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
      containers:
        - name: coordinator
          image: waddington:latest
          args: [serve, --db, /data/waddington.db, --listen, "0.0.0.0:8080", --web-dir, /usr/share/waddington/web]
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
  volumeClaimTemplates:
    - metadata:
        name: data
      spec:
        accessModes: [ReadWriteOnce]
        resources:
          requests:
            # A paper-scale study: 4.8 M episode rows (≈ 1 GB) and its replays (see the README).
            storage: 50Gi
