#!/usr/bin/env python3
"""Reruns rows of a study's trials.csv from their `command` and checks the last-100 means.

Usage: rerun.py TRIALS_CSV BINARY [--rows N] [--pick SEED] [--row I ...] [--jobs J]

Each chosen row's `command` (a `waddington train …` line) runs with BINARY in place of
`waddington` and its `--out` in a temporary directory; the means of the output's last 100
episodes are then compared with the row's `*_last100` values, which must be equal exactly
(both are the mean of the same shortest-round-trip decimals). The rows are `--row` indices
(0-based, in the file's order) or `--rows N` drawn at random by Python's generator seeded with
`--pick` (default 25). Prints one line per row and exits non-zero on any difference.
Standard library only.
"""

import argparse
import csv
import math
import os
import random
import shlex
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor

LAST = 100


def last100(path, metric):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    values = [float(r[metric]) for r in rows[-LAST:]]
    values = [v for v in values if not math.isnan(v)]
    return sum(values) / len(values) if values else None


def rerun(binary, index, row, workdir):
    argv = shlex.split(row["command"])
    argv[0] = binary
    out = os.path.join(workdir, f"row{index}.csv")
    argv[argv.index("--out") + 1] = out
    done = subprocess.run(argv, capture_output=True, text=True)
    if done.returncode != 0:
        return index, [f"exit {done.returncode}: {done.stderr.strip()[-300:]}"]
    wrong = []
    for key, want in row.items():
        if not key.endswith(f"_last{LAST}") or want == "":
            continue
        got = last100(out, key[: -len(f"_last{LAST}")])
        if got is None or float(want) != got:
            wrong.append(f"{key}: row {want}, rerun {got!r}")
    return index, wrong


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("trials_csv")
    ap.add_argument("binary")
    ap.add_argument("--rows", type=int, default=1)
    ap.add_argument("--pick", type=int, default=25)
    ap.add_argument("--row", type=int, action="append")
    ap.add_argument("--jobs", type=int, default=1)
    args = ap.parse_args()
    with open(args.trials_csv, newline="") as f:
        table = list(csv.DictReader(f))
    chosen = args.row or sorted(random.Random(args.pick).sample(range(len(table)), args.rows))
    failed = 0
    with tempfile.TemporaryDirectory() as workdir, ThreadPoolExecutor(args.jobs) as pool:
        for index, wrong in pool.map(lambda i: rerun(args.binary, i, table[i], workdir), chosen):
            r = table[index]
            label = f"row {index} ({r['curriculum']} {r['tactile']} {r['object']} seed {r['seed']} {r['lr_schedule']})"
            if wrong:
                failed += 1
                print(f"{label}: DIFFERS — " + "; ".join(wrong))
            else:
                print(f"{label}: every last-{LAST} mean equal")
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
