#!/usr/bin/env python3
"""Screen S15's tables (preregistration.md): ../screen.py's per-trial measures for each world of
the sweep, and the world decision (exact McNemar test on the seeds' paired holds).

Usage: analyse.py URL [OUT_DIR]. Writes OUT_DIR/trials.csv and OUT_DIR/summary.json. Needs scipy.
"""

import json
import os
import sys

from scipy.stats import binomtest

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
import screen  # noqa: E402

PREFIX = "screen S15:"
POOLED = {"S12": (18, 20), "S14 (episodes 901-1,000)": (16, 20)}  # earlier fresh No-tactile sets


def mcnemar_exact(b, c):
    """Two-sided exact McNemar p of b against c discordant pairs (binomial, p = 1/2)."""
    return float(binomtest(min(b, c), b + c).pvalue) if b + c else 1.0


def main():
    base = sys.argv[1].rstrip("/")
    out = sys.argv[2] if len(sys.argv) > 2 else os.path.dirname(os.path.abspath(__file__))
    sweep = next(s for s in screen.get(f"{base}/api/sweeps")["sweeps"] if s["name"].startswith(PREFIX))
    table = []
    for t in screen.get(f"{base}/api/sweeps/{sweep['id']}/trials")["trials"]:
        rows = screen.get(f"{base}/api/trials/{t['id']}/episodes")["episodes"]
        row = screen.trial_row(t, rows) if t["state"] == "done" and len(rows) >= screen.EPISODES else {"tactile": t["tactile"], "seed": t["seed"], "state": t["state"]}
        table.append({"world": t["variant"], **row})
    table.sort(key=lambda r: (r["world"], r["seed"]))
    screen.write_csv(os.path.join(out, "trials.csv"), table)
    worlds = sorted({r["world"] for r in table})
    by = {w: {r["seed"]: r for r in table if r["world"] == w and "hold" in r} for w in worlds}
    summary = {"sweep": sweep["name"], "trials": len(table), "worlds": {}}
    for w in worlds:
        done = list(by[w].values())
        summary["worlds"][w] = {"finished": len(done), "holds": sum(r["hold"] for r in done),
                                "holds_with_grasp": sum(r["hold"] and r["grasp"] for r in done), "floors": sum(r["floor"] for r in done),
                                "mean_lift_success_pct_901_1000": round(screen.mean([r["lift_success_pct_901_1000"] for r in done]), 2)}
    planar, joint = by.get("planar locks", {}), by.get("joint rows", {})
    seeds = sorted(set(planar) & set(joint))
    only_joint = sum(joint[s]["hold"] and not planar[s]["hold"] for s in seeds)
    only_planar = sum(planar[s]["hold"] and not joint[s]["hold"] for s in seeds)
    p = mcnemar_exact(only_joint, only_planar)
    complete = len(seeds) == 20
    summary["decision"] = {"paired_seeds": len(seeds), "joint_rows_only_holds": only_joint, "planar_only_holds": only_planar,
                           "mcnemar_exact_p": round(p, 4),
                           "default_world": ("joint rows" if only_joint > only_planar and p < 0.05 else "planar locks") if complete else "no verdict: the screen has not finished"}
    k = summary["worlds"].get("planar locks", {}).get("holds", 0) + sum(h for h, _ in POOLED.values())
    n = summary["worlds"].get("planar locks", {}).get("finished", 0) + sum(n for _, n in POOLED.values())
    summary["lift_kl_fresh_no_tactile_pooled"] = {"sets": ["S15 planar", *POOLED], "holds": k, "seeds": n, "wilson95": screen.wilson(k, n) if n else None}
    with open(os.path.join(out, "summary.json"), "w") as f:
        json.dump(summary, f, indent=1)
    print(json.dumps(summary, indent=1))


if __name__ == "__main__":
    main()
