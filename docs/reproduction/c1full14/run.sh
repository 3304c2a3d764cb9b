#!/usr/bin/env bash
# Runs S14 as pre-registered (../run_screen.sh with the adopted candidate's sweep).
# Usage: run.sh BINARY DIR kl01-then-03|kl01-then-02-std05, or run.sh BINARY DIR --resume.
here=$(cd "$(dirname "$0")" && pwd)
case $3 in
  kl01-then-03|kl01-then-02-std05) sweep="$here/as-run/s14-c1-$3.json" ;;
  --resume) sweep=--resume ;;
  *) echo "usage: run.sh BINARY DIR kl01-then-03|kl01-then-02-std05|--resume" >&2; exit 2 ;;
esac
exec "$here/../run_screen.sh" "$1" "$2" "$sweep"
