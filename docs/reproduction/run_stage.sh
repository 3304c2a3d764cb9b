#!/usr/bin/env bash
# Runs a staged hold screen (S12, S13) as pre-registered: ../run_screen.sh with one stage's sweep.
# Usage: run_stage.sh SCREEN_DIR BINARY DIR 1|2|--resume (stage 1: as-run/*-stage1-none.json,
# stage 2: as-run/*-stage2-3d.json, only if stage 1 advanced, in a fresh DIR).
screen=$1; shift
case $3 in
  1) sweep=$(ls "$screen"/as-run/*-stage1-none.json) ;;
  2) sweep=$(ls "$screen"/as-run/*-stage2-3d.json) ;;
  --resume) sweep=--resume ;;
  *) echo "usage: run.sh BINARY DIR 1|2|--resume" >&2; exit 2 ;;
esac
exec "$(dirname "$0")/run_screen.sh" "$1" "$2" "$sweep"
