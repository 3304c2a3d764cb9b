#!/usr/bin/env bash
# The ten-seed core in lift-wide as it is run: one coordinator, two single-slot workers, the
# frozen release binary of commit 6177c8f (built from a clean checkout of that commit; its
# `--version` says 0.1.0+6177c8f…), the database outside the repository.
#   run.sh BINARY DIR            submits sweep.json and runs it
#   run.sh BINARY DIR --resume   after a stop: the same database and binary, nothing resubmitted;
#                                trials resume from their checkpoints with the rows an
#                                undisturbed run gives
# Then, with the coordinator still up (127.0.0.1:8393):
#   python3 docs/results/analyse.py http://127.0.0.1:8393 6177c8f core-o1-wide --no-claims
#   python3 docs/results/c1_second_half.py http://127.0.0.1:8393 core-o1-wide
#   python3 docs/results/claims.py http://127.0.0.1:8393 docs/results/core-o1-wide \
#     --core "O1 core, lift-wide profile, seeds 1-10" --core-folder .
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
exec bash "$here/../../reproduction/run_screen.sh" "$1" "$2" "${3:-$here/sweep.json}"
