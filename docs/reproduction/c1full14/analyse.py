#!/usr/bin/env python3
"""S14's tables (preregistration.md): the documented command's 2,000-episode C1 trials, read from
the coordinator that ran them.

Usage: analyse.py URL [OUT_DIR]. Writes OUT_DIR/trials.csv (one row per seed: the hold read at
episodes 901-1,000 with screen.py's columns, and the second half's end, episodes 1,901-2,000) and
OUT_DIR/summary.json (the primary: the mean over seeds of lift success in 901-1,000, target 85 %).
"""

import json
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
import screen  # noqa: E402

PREFIX = "S14:"
EPISODES = 2000
TARGET_MEAN_PCT = 85.0

if __name__ == "__main__":
    base = sys.argv[1].rstrip("/")
    out = sys.argv[2] if len(sys.argv) > 2 else "."
    sweep = next(s for s in screen.get(f"{base}/api/sweeps")["sweeps"] if s["name"].startswith(PREFIX))
    table = []
    for t in screen.get(f"{base}/api/sweeps/{sweep['id']}/trials")["trials"]:
        rows = screen.get(f"{base}/api/trials/{t['id']}/episodes")["episodes"]
        if t["state"] != "done" or len(rows) < EPISODES:
            table.append({"seed": t["seed"], "state": t["state"], "episodes": len(rows)})
            continue
        row = screen.trial_row(t, rows)
        end = {k: round(screen.window(rows, 1901, 2000, k), 2) for k in
               ("lift_success_pct", "grasp_pct", "contact_pct", "mean_lift_mm", "rotations", "cumulative_reward")}
        row.update({f"{k}_1901_2000": v for k, v in end.items()})
        table.append(row)
    table.sort(key=lambda r: r["seed"])
    screen.write_csv(f"{out}/trials.csv", table)
    done = [r for r in table if "hold" in r]
    primary = screen.mean([r["lift_success_pct_901_1000"] for r in done])
    summary = {
        "sweep": sweep["name"], "trials": len(table), "finished": len(done),
        "mean_lift_success_pct_901_1000": round(primary, 2), "target_mean_pct": TARGET_MEAN_PCT,
        "target_met": len(done) == len(table) and primary >= TARGET_MEAN_PCT,
        "holds": sum(r["hold"] for r in done), "holds_with_grasp": sum(r["hold"] and r["grasp"] for r in done),
        "floors": sum(r["floor"] for r in done),
        "end_1901_2000_means": {k: round(screen.mean([r[f"{k}_1901_2000"] for r in done]), 2) for k in
                                ("lift_success_pct", "grasp_pct", "rotations", "cumulative_reward")},
    }
    with open(f"{out}/summary.json", "w") as f:
        json.dump(summary, f, indent=1)
    for r in table:
        print(r)
    print(json.dumps(summary, indent=1))
