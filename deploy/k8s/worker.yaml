# Workers: a Deployment you scale (kubectl scale deployment/waddington-worker --replicas=50).
# Each pod runs one `waddington work` with one slot per CPU it requests; pods keep nothing on
# disk. On scale-down Kubernetes sends SIGTERM: each slot checkpoints, uploads and releases its
# trial within the grace period, and another worker resumes it.
# tests/it/deploy_files.rs checks the command against the binary's real flags.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: waddington-worker
spec:
  replicas: 4
  selector:
    matchLabels: {app: waddington, role: worker}
  template:
    metadata:
      labels: {app: waddington, role: worker}
    spec:
      terminationGracePeriodSeconds: 60
      containers:
        - name: worker
          image: waddington:latest
          # Batches of 64 episodes or 8 s: one coordinator keeps thousands of slots (docs/deploy.md).
          args: [work, --server, "http://waddington:8080", --slots, "2", --batch-episodes, "64", --batch-interval-s, "8"]
          env:
            - name: WADDINGTON_WORKER_TOKEN
              valueFrom: {secretKeyRef: {name: waddington-tokens, key: worker-token}}
          resources:
            # One slot per core: --slots above equals the CPUs requested.
            requests: {cpu: "2", memory: 1Gi}
            limits: {cpu: "2", memory: 1Gi}
