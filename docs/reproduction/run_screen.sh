#!/usr/bin/env bash
# Runs a hold screen through the service: one coordinator, two single-slot workers, one sweep.
# Usage: run_screen.sh BINARY DIR SWEEP_JSON   (DIR gets the database and logs), or
#        run_screen.sh BINARY DIR --resume     (the same database and binary after a stop:
#        nothing is resubmitted; trials resume from their checkpoints and give exactly the rows
#        an undisturbed run would).
set -euo pipefail
bin=$1; dir=$2; sweep=$3
mkdir -p "$dir"
export WADDINGTON_WORKER_TOKEN=screen-worker WADDINGTON_ADMIN_TOKEN=screen-admin
"$bin" serve --db "$dir/screen.db" --listen 127.0.0.1:8393 >>"$dir/serve.log" 2>&1 &
sleep 2  # then submit; a refused definition stops the script before any worker starts
if [ "$sweep" != "--resume" ]; then
  curl -s --fail-with-body -X POST http://127.0.0.1:8393/api/sweeps -H "Authorization: Bearer $WADDINGTON_ADMIN_TOKEN" \
    -H 'Content-Type: application/json' -d @"$sweep" | head -c 300; echo
fi
for w in a b; do
  "$bin" work --server http://127.0.0.1:8393 --slots 1 --name "screen-$w" >>"$dir/work-$w.log" 2>&1 &
done
wait
