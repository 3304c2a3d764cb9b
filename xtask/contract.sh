#!/usr/bin/env bash
# Holds api.yaml against a live coordinator with schemathesis (every check, the stateful phase
# included), once with each of the admin, worker and read tokens. Run by `cargo xtask test`, which
# builds target/release/waddington (or $WADDINGTON) and puts schemathesis on PATH; exits non-zero
# on any failure.
# ST_MAX_TIME bounds each run (seconds, default 90).
set -euo pipefail
cd "$(dirname "$0")/.."

bin="${WADDINGTON:-${CARGO_TARGET_DIR:-target}/release/waddington}"
max_time="${ST_MAX_TIME:-90}"
command -v schemathesis >/dev/null 2>&1 || { echo "schemathesis is not on PATH: run this through cargo xtask test"; exit 1; }
tmp="$(mktemp -d)"
port="$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')"
admin="ci-admin-$RANDOM$RANDOM"
worker="ci-worker-$RANDOM$RANDOM"
read="ci-read-$RANDOM$RANDOM"
"$bin" serve --db "$tmp/st.db" --listen "127.0.0.1:$port" --admin-token "$admin" --worker-token "$worker" --read-token "$read" \
  --lease-ttl-s 5 --event-stream-max-s 1 >"$tmp/serve.log" 2>&1 &
pid=$!
trap 'kill "$pid" 2>/dev/null || true; wait "$pid" 2>/dev/null || true; rm -rf "$tmp"' EXIT
up=0
for _ in $(seq 100); do
  curl -fsS "http://127.0.0.1:$port/healthz" >/dev/null 2>&1 && { up=1; break; }
  sleep 0.1
done
[ "$up" -eq 1 ] || { echo "the coordinator did not start:"; cat "$tmp/serve.log"; exit 1; }

status=0
# large_base_example is a health check of schemathesis' own input generator, not a check of
# the API: it once aborted the fuzzing of GET /api/trials/{id} (one integer path parameter) on
# a loaded machine and passed on rerun with the same seed and schema, so it is suppressed;
# every API check still runs.
for token in "$admin" "$worker" "$read"; do
  schemathesis --config-file xtask/schemathesis.toml run api.yaml --url "http://127.0.0.1:$port" --max-time "$max_time" \
    --header "Authorization: Bearer $token" --request-timeout 40 --seed 1 --suppress-health-check=large_base_example || status=1
done
[ "$status" -eq 0 ] || { echo "schemathesis found failures; coordinator log: $tmp/serve.log"; tail -20 "$tmp/serve.log"; }
exit "$status"
