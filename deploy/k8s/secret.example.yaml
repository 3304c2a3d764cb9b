# The tokens both manifests read. Create it with real values, not this file's:
#   kubectl create secret generic waddington-tokens \
#     --from-literal=worker-token=$(openssl rand -hex 16) --from-literal=admin-token=$(openssl rand -hex 16)
apiVersion: v1
kind: Secret
metadata:
  name: waddington-tokens
type: Opaque
stringData:
  worker-token: replace-me
  admin-token: replace-me
