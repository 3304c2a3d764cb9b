#!/usr/bin/env python3
"""The studies' tables, figures and claim table, read from the coordinator that ran them.

Usage: analyse.py URL COMMIT [STUDY ...] [--no-claims]

For each study folder beside this script (default: every folder with a `sweep.json`), finds the
sweep of the same name on the coordinator and writes, in the folder, trials.csv (one row per trial: its factors, the means of its last 100 episodes,
the commit whose binary ran it and the `waddington train` line that reruns it, from the
coordinator's `train_command`), OUT_DIR/summary.json (the coordinator's summary) and the
coordinator's figures as <name>.svg; a study not on the coordinator is skipped. Then the claim
table (claims.py: claims.md and claims.json here), unless `--no-claims` (a study whose claims
are tabled on their own, as core-o1-wide's are in its folder). A row's `commit` is the service's record of
the builds that stored its rows (`builds` of GET /api/trials/{id}); COMMIT stands in for trials
whose rows were stored before the service kept that record. The claim table needs numpy and scipy; the rest only the standard
library.
"""

import csv
import json
import os
import sys
import urllib.request

HERE = os.path.dirname(os.path.abspath(__file__))

FIGURES = ("waddington", "joint", "reward-boxplots", "violins", "scheduler", "hold")
LAST = 100
METRICS = ("lift_success_pct", "rotations", "mean_lift_mm", "contact_pct", "grasp_pct", "cumulative_reward")


def get(url, raw=False):
    with urllib.request.urlopen(url, timeout=300) as r:
        return r.read().decode() if raw else json.load(r)


def mean(xs):
    xs = [x for x in xs if x is not None]
    return sum(xs) / len(xs) if xs else None


def study(base, out, commit):
    with open(os.path.join(out, "sweep.json")) as f:
        name = json.load(f)["name"]
    sweep = next((s for s in get(f"{base}/api/sweeps")["sweeps"] if s["name"] == name), None)
    if sweep is None:
        print(f"{out}: no sweep named {name!r} on this coordinator; skipped")
        return
    sid = sweep["id"]
    rows = []
    for t in get(f"{base}/api/sweeps/{sid}/trials")["trials"]:
        trial = get(f"{base}/api/trials/{t['id']}")
        spec = trial["spec"]
        eps = get(f"{base}/api/trials/{t['id']}/episodes")["episodes"]
        last = [e for e in eps if e["episode"] > spec["episodes"] - LAST]
        row = {
            "profile": spec.get("profile", "paper"),
            "world": "planar" if spec.get("world", {}).get("planar_body_locks", True) else "joint-row",
            "curriculum": t["curriculum"], "tactile": t["tactile"], "object": t["object"], "seed": t["seed"],
            "lr_schedule": t["lr_schedule"], "episodes": spec["episodes"], "state": t["state"], "episodes_stored": len(eps),
        }
        for m in METRICS:
            v = mean([e.get(m) for e in last]) if len(last) == LAST else None
            row[f"{m}_last{LAST}"] = v  # full precision: a rerun's mean must equal it exactly
        # The service's record of the builds that stored the rows (coordinators from migration
        # 0013 on); for rows stored before it, the commit given on the command line.
        commits = [b.get("commit") for b in trial.get("builds", [])]
        row["commit"] = " ".join(c for c in commits if c) if commits and all(commits) else commit
        row["command"] = trial["train_command"] + f" --out {t['curriculum']}-{t['tactile']}-{t['object']}-s{t['seed']}-{t['lr_schedule']}.csv"
        rows.append(row)
    rows.sort(key=lambda r: (r["object"], r["curriculum"], r["tactile"], r["seed"], r["lr_schedule"]))
    with open(f"{out}/trials.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    with open(f"{out}/summary.json", "w") as f:
        json.dump(get(f"{base}/api/sweeps/{sid}/summary"), f, indent=1)
    schedules = {r["lr_schedule"] for r in rows}
    for name in FIGURES:
        if name == "scheduler" and len(schedules) < 2:
            continue  # the scheduler figure compares schedules; one schedule has nothing to show
        try:
            svg = get(f"{base}/api/sweeps/{sid}/figures/{name}.svg", raw=True)
        except Exception as e:  # a figure without data
            print(f"{name}.svg: {e}")
            continue
        with open(f"{out}/{name}.svg", "w") as f:
            f.write(svg)
    print(f"{len(rows)} trials of sweep {sid} ({sweep['name']}) -> {out}")


def main():
    args = [a for a in sys.argv[1:] if a != "--no-claims"]
    base, commit = args[0].rstrip("/"), args[1]
    names = args[2:] or sorted(d for d in os.listdir(HERE) if os.path.isfile(os.path.join(HERE, d, "sweep.json")))
    for name in names:
        study(base, os.path.join(HERE, name), commit)
    if "--no-claims" in sys.argv:
        return
    sys.argv = [os.path.join(HERE, "claims.py"), base, HERE]
    import claims
    claims.main()


if __name__ == "__main__":
    main()
