#!/usr/bin/env bash
# Runs screen S13 as pre-registered (../run_screen.sh with one stage's sweep).
# Usage: run.sh BINARY DIR 1   (stage 1, No-tactile), or run.sh BINARY DIR 2 (stage 2, 3D-force;
# only if stage 1 advanced, in a fresh DIR), or run.sh BINARY DIR --resume after a stop.
here=$(cd "$(dirname "$0")" && pwd)
case $3 in
  1) sweep="$here/as-run/s13-stage1-none.json" ;;
  2) sweep="$here/as-run/s13-stage2-3d.json" ;;
  --resume) sweep=--resume ;;
  *) echo "usage: run.sh BINARY DIR 1|2|--resume" >&2; exit 2 ;;
esac
exec "$here/../run_screen.sh" "$1" "$2" "$sweep"
