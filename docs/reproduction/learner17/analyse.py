#!/usr/bin/env python3
"""Screen S17's tables (preregistration.md): ../screen.py's per-trial measures for every
candidate of both stages, plus the mechanism check's early contact; stage 1's winner; the
adoption rule on stage 2 (both tactile modes).

Usage: analyse.py URL [OUT_DIR]. Writes OUT_DIR/trials.csv and OUT_DIR/summary.json. Needs scipy.
"""

import json
import os
import sys

from scipy.stats import fisher_exact

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
import screen  # noqa: E402

PREFIX = "screen S17 stage "
LIFT_KL = (51, 60)   # lift-kl's holds on fresh No-tactile seeds (S12, S14, S15 planar)
WIN_HOLDS = 18       # of 20: stage 1's bar for a winner, and stage 2's in each tactile mode
SEEDS = 20


def stage_rows(base, sweep):
    stage = int(sweep["name"][len(PREFIX)])
    rows = []
    for t in screen.get(f"{base}/api/sweeps/{sweep['id']}/trials")["trials"]:
        eps = screen.get(f"{base}/api/trials/{t['id']}/episodes")["episodes"]
        if t["state"] == "done" and len(eps) >= screen.EPISODES:
            row = screen.trial_row(t, eps)
            row["contact_pct_1_100"] = round(screen.window(eps, 1, 100, "contact_pct"), 2)
            row["contact_pct_101_200"] = round(screen.window(eps, 101, 200, "contact_pct"), 2)
        else:
            row = {"tactile": t["tactile"], "seed": t["seed"], "state": t["state"], "episodes": len(eps)}
        rows.append({"stage": stage, "candidate": t["variant"], **row})
    return rows


def counts(rows):
    done = [r for r in rows if "hold" in r]
    return {"finished": len(done), "holds": sum(r["hold"] for r in done),
            "holds_with_grasp": sum(r["hold"] and r["grasp"] for r in done), "floors": sum(r["floor"] for r in done),
            "mean_lift_success_pct_901_1000": round(screen.mean([r["lift_success_pct_901_1000"] for r in done]), 2) if done else None,
            "median_contact_pct_101_200": round(sorted(r["contact_pct_101_200"] for r in done)[len(done) // 2], 2) if done else None}


def cells(table, stage):
    """{candidate: {tactile: counts}} for one stage."""
    out = {}
    for r in table:
        if r["stage"] == stage:
            out.setdefault(r["candidate"], {}).setdefault(r["tactile"], [])
    for cand, modes in out.items():
        for mode in modes:
            modes[mode] = counts([r for r in table if r["stage"] == stage and r["candidate"] == cand and r["tactile"] == mode])
    return out


def main():
    base = sys.argv[1].rstrip("/")
    out = sys.argv[2] if len(sys.argv) > 2 else os.path.dirname(os.path.abspath(__file__))
    sweeps = [s for s in screen.get(f"{base}/api/sweeps")["sweeps"] if s["name"].startswith(PREFIX)]
    table = sorted((r for s in sweeps for r in stage_rows(base, s)), key=lambda r: (r["stage"], r["candidate"], r["tactile"], r["seed"]))
    screen.write_csv(os.path.join(out, "trials.csv"), table)
    summary = {"sweeps": sorted(s["name"] for s in sweeps), "stages": {"1": cells(table, 1), "2": cells(table, 2)}}
    s1 = {c: m["none"] for c, m in summary["stages"]["1"].items()}
    complete1 = len(s1) == 2 and all(c["finished"] == SEEDS for c in s1.values())
    ranked = sorted(s1, key=lambda c: (s1[c]["holds"], s1[c]["mean_lift_success_pct_901_1000"] or 0), reverse=True)
    winner = ranked[0] if complete1 and s1[ranked[0]]["holds"] >= WIN_HOLDS else None
    summary["stage1_winner"] = winner if complete1 else "no verdict: stage 1 has not finished"
    s2 = summary["stages"]["2"].get(winner) if winner else None
    if winner and s2 and all(s2.get(m, {}).get("finished") == SEEDS for m in ("none", "3d")):
        summary["adopted"] = all(s2[m]["holds"] >= WIN_HOLDS for m in ("none", "3d"))
        k = s1[winner]["holds"] + s2["none"]["holds"]
        _, p = fisher_exact([[k, 2 * SEEDS - k], [LIFT_KL[0], LIFT_KL[1] - LIFT_KL[0]]], alternative="greater")
        summary["winner_pooled_no_tactile"] = {"holds": k, "seeds": 2 * SEEDS, "wilson95": screen.wilson(k, 2 * SEEDS),
                                               "fisher_one_sided_p_vs_lift_kl_51_of_60": round(float(p), 4)}
    elif winner:
        summary["adopted"] = "no verdict: stage 2 has not finished"
    else:
        summary["adopted"] = False if complete1 else "no verdict"
    with open(os.path.join(out, "summary.json"), "w") as f:
        json.dump(summary, f, indent=1)
    print(json.dumps(summary, indent=1))


if __name__ == "__main__":
    main()
