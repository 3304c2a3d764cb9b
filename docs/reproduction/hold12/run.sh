#!/usr/bin/env bash
# Runs screen S12 as pre-registered. Usage: run.sh BINARY DIR 1 (stage 1, No-tactile), run.sh
# BINARY DIR 2 (stage 2, 3D-force; only if stage 1 advanced, in a fresh DIR), or --resume.
here=$(cd "$(dirname "$0")" && pwd)
exec "$here/../run_stage.sh" "$here" "$@"
