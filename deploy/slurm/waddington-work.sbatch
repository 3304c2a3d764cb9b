#!/bin/bash
# Workers on a Slurm cluster: an array of `waddington work` processes, each with one slot per
# core Slurm allocates it. The coordinator runs elsewhere (a login or service node, or the
# Kubernetes manifests next door); workers only need to reach it over HTTP.
#
#   export WADDINGTON_SERVER=http://coordinator-host:8080
#   export WADDINGTON_WORKER_TOKEN=...            # never on the command line: ps would show it
#   sbatch deploy/slurm/waddington-work.sbatch    # or: sbatch --array=0-63 --cpus-per-task=16 ...
#
# sbatch passes the submitting shell's environment on (--export=ALL, Slurm's default), and
# `waddington work` reads WADDINGTON_SERVER and WADDINGTON_WORKER_TOKEN from it. Two minutes
# before the time limit Slurm sends SIGTERM: every slot checkpoints its trial, uploads what it
# holds and releases the lease, so the next worker resumes it without a failed attempt. A
# pre-empted or killed task just stops heartbeating and its trials are requeued after the TTL.
# tests/it/deploy_files.rs checks the command below against the binary's real flags.
#SBATCH --job-name=waddington-work
#SBATCH --array=0-15
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=8
#SBATCH --mem-per-cpu=500M
#SBATCH --time=12:00:00
#SBATCH --signal=B:TERM@120
#SBATCH --output=waddington-work-%A_%a.log
set -euo pipefail

: "${WADDINGTON_SERVER:?export WADDINGTON_SERVER=http://coordinator-host:8080 before sbatch}"
: "${WADDINGTON_WORKER_TOKEN:?export WADDINGTON_WORKER_TOKEN before sbatch}"
WADDINGTON="${WADDINGTON_BIN:-waddington}"

# exec: the worker itself receives Slurm's SIGTERM. --exit-when-idle ends the task (and frees
# its cores) once the queue is empty. Batches of 64 episodes or 8 s: four times fewer requests,
# so one coordinator keeps thousands of slots (docs/deploy.md, "Many slots").
exec "$WADDINGTON" work \
    --server "$WADDINGTON_SERVER" \
    --slots "${SLURM_CPUS_PER_TASK:-1}" \
    --name "slurm-${SLURM_ARRAY_JOB_ID:-0}-${SLURM_ARRAY_TASK_ID:-0}" \
    --batch-episodes 64 --batch-interval-s 8 \
    --exit-when-idle
