#!/usr/bin/env bash
# Runs screen S11 as pre-registered (../run_screen.sh with its sweep). Usage: run.sh BINARY DIR.
here=$(cd "$(dirname "$0")" && pwd)
exec "$here/../run_screen.sh" "$1" "$2" "$here/as-run/s11-lift-kl01-then-02-both.json"
