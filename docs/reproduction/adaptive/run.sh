#!/usr/bin/env bash
# Runs the adaptive-curricula comparison A1 as pre-registered (../run_screen.sh with the sweep
# its learner rule picks). Usage: run.sh BINARY DIR LEARNER, LEARNER kl02 or kl02-ar95.
here=$(cd "$(dirname "$0")" && pwd)
exec "$here/../run_screen.sh" "$1" "$2" "$here/as-run/a1-$3.json"
