#!/usr/bin/env python3
"""Comparison A1's tables (preregistration.md), read from the coordinator that ran it.

Usage: analyse.py URL [OUT_DIR]. Reads every trial of the sweep whose name starts with
"adaptive A1:" and writes OUT_DIR/trials.csv (one row per trial), OUT_DIR/summary.json (per
curriculum and per fixed/adaptive pair) and prints both. Standard library only.
"""

import csv
import json
import os
import sys
import urllib.request

HOLD_PCT = 85.0          # lift success that counts as holding (the screens' rule)
WINDOW = 50              # episodes per window when timing the hold after the switch
PAIRS = [("C1", "C1a"), ("C5", "C5a")]


def get(url):
    with urllib.request.urlopen(url, timeout=300) as r:
        return json.load(r)


def mean(xs):
    return sum(xs) / len(xs) if xs else float("nan")


def trial_row(base, t):
    detail = get(f"{base}/api/trials/{t['id']}")
    rows = get(f"{base}/api/trials/{t['id']}/episodes")["episodes"]
    rows.sort(key=lambda r: r["episode"])
    switch = (detail.get("switch_episodes") or [None])[0]
    end = rows[-100:]
    before = [r for r in rows if switch is not None and switch - 100 < r["episode"] <= switch]
    # Episodes from the switch to the end of the first 50-episode window after it that holds.
    to_hold = None
    after = [r for r in rows if switch is not None and r["episode"] > switch]
    for k in range(WINDOW, len(after) + 1):
        if mean([r["lift_success_pct"] for r in after[k - WINDOW:k]]) >= HOLD_PCT:
            to_hold = k
            break
    return {
        "trial_id": t["id"],
        "curriculum": t["curriculum"],
        "seed": t["seed"],
        "episodes": len(rows),
        "switch_episode": switch,
        "lift_success_pct_before_switch100": round(mean([r["lift_success_pct"] for r in before]), 2),
        "episodes_to_hold_after_switch": to_hold,
        "lift_success_pct_last100": round(mean([r["lift_success_pct"] for r in end]), 2),
        "rotations_last100": round(mean([r["rotations"] for r in end]), 3),
        "return_last100": round(mean([r["cumulative_reward"] for r in end]), 1),
        "grasp_pct_last100": round(mean([r.get("grasp_pct") or 0.0 for r in end]), 2),
        "holds_at_end": mean([r["lift_success_pct"] for r in end]) >= HOLD_PCT,
    }


def main():
    base = sys.argv[1].rstrip("/")
    out = sys.argv[2] if len(sys.argv) > 2 else "."
    sweeps = get(f"{base}/api/sweeps")
    sweeps = sweeps.get("sweeps", sweeps)
    sweep = next(s for s in sweeps if s["name"].startswith("adaptive A1:"))
    trials = get(f"{base}/api/sweeps/{sweep['id']}/trials")
    trials = trials.get("trials", trials) if isinstance(trials, dict) else trials
    rows = [trial_row(base, t) for t in trials]
    rows.sort(key=lambda r: (r["curriculum"], r["seed"]))
    with open(os.path.join(out, "trials.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
        w.writeheader()
        w.writerows(rows)
    by = {}
    for r in rows:
        by.setdefault(r["curriculum"], {})[r["seed"]] = r
    summary = {"sweep": sweep["name"], "definition": sweep.get("definition"), "curricula": {}, "pairs": []}
    for c, seeds in by.items():
        rs = list(seeds.values())
        summary["curricula"][c] = {
            "seeds": len(rs),
            "mean_switch_episode": mean([r["switch_episode"] for r in rs if r["switch_episode"]]),
            "holds_at_end": sum(r["holds_at_end"] for r in rs),
            "mean_lift_success_pct_last100": round(mean([r["lift_success_pct_last100"] for r in rs]), 2),
            "mean_rotations_last100": round(mean([r["rotations_last100"] for r in rs]), 3),
            "mean_return_last100": round(mean([r["return_last100"] for r in rs]), 1),
        }
    for fixed, adaptive in PAIRS:
        common = sorted(set(by.get(fixed, {})) & set(by.get(adaptive, {})))
        pair = {"fixed": fixed, "adaptive": adaptive, "seeds": len(common)}
        for m in ("lift_success_pct_last100", "rotations_last100", "return_last100"):
            d = [by[adaptive][s][m] - by[fixed][s][m] for s in common]
            pair[m] = {"mean_difference_adaptive_minus_fixed": round(mean(d), 3), "adaptive_better": sum(x > 0 for x in d)}
        summary["pairs"].append(pair)
    with open(os.path.join(out, "summary.json"), "w") as f:
        json.dump(summary, f, indent=1)
    cols = list(rows[0].keys())
    print("| " + " | ".join(cols) + " |")
    print("|" + "---|" * len(cols))
    for r in rows:
        print("| " + " | ".join(str(r[c]) for c in cols) + " |")
    print(json.dumps({k: v for k, v in summary.items() if k != "definition"}, indent=1))


if __name__ == "__main__":
    main()
