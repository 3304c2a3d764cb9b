#!/usr/bin/env bash
# Continues this screen after a stop on the same database and binary. Usage: resume.sh BINARY DIR.
here=$(cd "$(dirname "$0")" && pwd)
exec "$here/../run_screen.sh" "$1" "$2" --resume
