#!/usr/bin/env python3
"""C1 per seed: the hold at the end of its lift-only half and what the lift-and-rotate half makes
of it, with the returns that explain the trade, read from the coordinator that ran a study.

Usage: c1_second_half.py URL STUDY. STUDY is a folder beside this script with a `sweep.json`
(its sweep is found on the coordinator by name). Writes STUDY/c1-second-half.csv (one row per
finished C1 trial: the hold read at episodes 901-1,000, the end at 1,901-2,000) and
STUDY/c1-second-half.md (the same as a table, and per tactile mode the mean return per episode
at the end of the trials that still hold the ball against those that let it go, and against
C2's and C3's ends: every one of them ends under the same lift-and-rotate reward), and prints
the Markdown. Standard library only.
"""

import json
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "reproduction"))
import screen  # noqa: E402  (the hold's thresholds and the window means of the screens)

HERE = os.path.dirname(os.path.abspath(__file__))
EPISODES = 2000
KEPT_PCT = 50.0   # in the band at least this often over episodes 1,901-2,000: the hold is kept
END = ("lift_success_pct", "grasp_pct", "mean_lift_mm", "rotations", "cumulative_reward")
MODES = {"none": "No-tactile", "3d": "3D-force"}


OTHERS = ("C2", "C3")  # the other curricula whose second half is lift-and-rotate


def finished_rows(base, name):
    """C1's rows (hold and end) and the other L+R curricula's ends, of the finished trials."""
    sweep = next((s for s in screen.get(f"{base}/api/sweeps")["sweeps"] if s["name"] == name), None)
    if sweep is None:
        sys.exit(f"no sweep named {name!r} on {base}")
    table, others = [], []
    for t in screen.get(f"{base}/api/sweeps/{sweep['id']}/trials")["trials"]:
        if t["curriculum"] not in ("C1",) + OTHERS or t["state"] != "done":
            continue
        rows = screen.get(f"{base}/api/trials/{t['id']}/episodes")["episodes"]
        if len(rows) < EPISODES:
            continue
        end = {f"{k}_1901_2000": round(screen.window(rows, 1901, 2000, k), 2) for k in END}
        if t["curriculum"] != "C1":
            others.append({"curriculum": t["curriculum"], "tactile": t["tactile"], "seed": t["seed"], **end})
            continue
        row = screen.trial_row(t, rows)
        row.update(end)
        row["kept"] = row["lift_success_pct_1901_2000"] >= KEPT_PCT
        table.append(row)
    return sorted(table, key=lambda r: (r["tactile"] != "none", r["seed"])), others


def ends(rs):
    """Mean lift success, turns and return per episode over episodes 1,901-2,000."""
    if not rs:
        return "-"
    m = lambda k: screen.mean([r[f"{k}_1901_2000"] for r in rs])
    return f"{m('lift_success_pct'):.0f} % / {m('rotations'):.1f} / {m('cumulative_reward'):.0f}"


def markdown(table, others, name):
    out = [f"# C1 per seed in {name!r}", "",
           f"The hold is read at episodes 901-1,000 (>= {screen.HOLD_PCT:g} % in the band), the end at 1,901-2,000; "
           f"'kept' means in the band >= {KEPT_PCT:g} % of the end's steps. Return: cumulative reward per episode.", "",
           "| tactile | seed | lift % 901-1,000 | grasp % | lift % 1,901-2,000 | grasp % | mean lift mm | turns per episode | return per episode | kept |",
           "|---|---|---|---|---|---|---|---|---|---|"]
    for r in table:
        out.append(f"| {MODES[r['tactile']]} | {r['seed']} | {'**%s**' % r['lift_success_pct_901_1000'] if r['hold'] else r['lift_success_pct_901_1000']} "
                   f"| {r['grasp_pct_901_1000']} | {r['lift_success_pct_1901_2000']} | {r['grasp_pct_1901_2000']} | {r['mean_lift_mm_1901_2000']} "
                   f"| {r['rotations_1901_2000']} | {r['cumulative_reward_1901_2000']} | {'yes' if r['kept'] else 'no'} |")
    out += ["", "The end under the lift-and-rotate reward, as mean lift success / turns per episode / return per episode "
            "(episodes 1,901-2,000; trials counted in brackets):", "",
            "| tactile | C1 held at the switch | C1, hold kept | C1, hold let go | " + " | ".join(OTHERS) + " |",
            "|---|---|---|---|" + "---|" * len(OTHERS)]
    for mode, label in MODES.items():
        held = [r for r in table if r["tactile"] == mode and r["hold"]]
        kept = [r for r in held if r["kept"]]
        gone = [r for r in held if not r["kept"]]
        n = sum(r["tactile"] == mode for r in table)
        rest = [[r for r in others if r["tactile"] == mode and r["curriculum"] == c] for c in OTHERS]
        out.append(f"| {label} | {len(held)} of {n} | {ends(kept)} ({len(kept)}) | {ends(gone)} ({len(gone)}) | "
                   + " | ".join(f"{ends(rs)} ({len(rs)})" for rs in rest) + " |")
    return "\n".join(out) + "\n"


if __name__ == "__main__":
    base, study = sys.argv[1].rstrip("/"), sys.argv[2]
    folder = os.path.join(HERE, study)
    with open(os.path.join(folder, "sweep.json")) as f:
        name = json.load(f)["name"]
    table, others = finished_rows(base, name)
    screen.write_csv(os.path.join(folder, "c1-second-half.csv"), table)
    text = markdown(table, others, name)
    with open(os.path.join(folder, "c1-second-half.md"), "w") as f:
        f.write(text)
    print(text)
