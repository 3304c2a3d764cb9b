#!/usr/bin/env bash
# Continues screen S4 after the machine stopped it: the same coordinator database, the same
# binary, two single-slot workers; nothing is resubmitted. Trials resume from their latest
# checkpoints and give exactly the rows an undisturbed run would (a trial is deterministic).
# Usage: resume.sh BINARY DIR (the DIR that run.sh was given).
set -euo pipefail
bin=$1; dir=$2
export WADDINGTON_WORKER_TOKEN=screen-worker WADDINGTON_ADMIN_TOKEN=screen-admin
"$bin" serve --db "$dir/screen.db" --listen 127.0.0.1:8393 >>"$dir/serve.log" 2>&1 &
sleep 2
for w in a b; do
  "$bin" work --server http://127.0.0.1:8393 --slots 1 --name "screen-$w" >>"$dir/work-$w.log" 2>&1 &
done
wait
