#!/usr/bin/env bash
# Runs screen S4 as pre-registered: one coordinator, two single-slot workers, one sweep.
# Usage: run.sh BINARY DIR (DIR gets the database and logs).
set -euo pipefail
bin=$1; dir=$2; here=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$dir"
export WADDINGTON_WORKER_TOKEN=screen-worker WADDINGTON_ADMIN_TOKEN=screen-admin
"$bin" serve --db "$dir/screen.db" --listen 127.0.0.1:8393 >"$dir/serve.log" 2>&1 &
sleep 2  # then submit; a refused definition stops the script before any worker starts
curl -sf -X POST http://127.0.0.1:8393/api/sweeps -H "Authorization: Bearer $WADDINGTON_ADMIN_TOKEN" \
  -H 'Content-Type: application/json' -d @"$here/as-run/s4-lift-kl01.json" | head -c 300; echo
for w in a b; do
  "$bin" work --server http://127.0.0.1:8393 --slots 1 --name "screen-$w" >"$dir/work-$w.log" 2>&1 &
done
wait
