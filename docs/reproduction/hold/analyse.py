#!/usr/bin/env python3
"""The hold screen's tables, read from the coordinator that ran it (preregistration.md).

Usage: analyse.py URL [OUT_DIR]. For every trial of the screen's sweeps (found by name) it
reads the episode rows and the replay stored at episode 1,000, and writes OUT_DIR/trials.csv
(one row per trial), OUT_DIR/summary.json (the pre-registered counts and tests), and prints
both. Standard library only.
"""

import csv
import json
import math
import sys
import urllib.request

HOLD_PCT = 85.0          # lift success in episodes 901-1,000 that counts as a hold
GRASP_SHARE_PCT = 50.0   # replay frames in the band with >= 2 pads pressing that count as a grasp
# Screen label -> the sweep name's prefix. H1 was cut to its first two trials (seeds 101, 102,
# full C1) by the pre-registration's amendment 1; H1h holds the hold for No-tactile.
SWEEPS = {"H1": "hold screen H1:", "H1h": "hold screen H1h:", "H2": "hold screen H2:", "H3": "hold screen H3:"}
PADS = ("pad_index_n", "pad_middle_n", "pad_thumb_n")
LIFT_NORM_HOLDS, LIFT_NORM_SEEDS = 16, 30   # the screen of reproduction.md §3.1


def get(url):
    with urllib.request.urlopen(url, timeout=120) as r:
        return json.load(r)


def mean(xs):
    return sum(xs) / len(xs) if xs else float("nan")


def window(rows, lo, hi, key):
    return mean([r[key] for r in rows if lo <= r["episode"] <= hi and r.get(key) is not None])


def replay_grasp(replay):
    """Share of frames (%) with the ball's centre in the band and >= 2 pads pressing."""
    cols = replay["columns"]
    z, pads = cols.index("ball_z"), [cols.index(p) for p in PADS]
    lo, hi = replay["geometry"]["lift_band_z_m"]
    frames = replay["frames"]
    held = sum(1 for f in frames if lo <= f[z] <= hi and sum(f[p] > 0 for p in pads) >= 2)
    return 100.0 * held / len(frames)


def end_state(row):
    """What the last 100 episodes do: hold (in the band most of the time), roll (no lift, turning),
    or neither; the thresholds are descriptive, not pre-registered."""
    lift, rot = row["lift_success_pct_1901_2000"], row["rotations_1901_2000"]
    if lift >= 50:
        return "hold and turn" if rot >= 1 else "hold"
    if lift < 10 and rot >= 3:
        return "roll"
    return "other"


def fisher_one_sided(a, n1, b, n2):
    """P(X >= a) for the first group's successes under the hypergeometric null (a of n1 vs b of n2)."""
    k, n = a + b, n1 + n2
    p = lambda x: math.comb(n1, x) * math.comb(n2, k - x) / math.comb(n, k)
    return sum(p(x) for x in range(a, min(n1, k) + 1))


def mcnemar_exact(b, c):
    """Two-sided exact McNemar p from the discordant pairs b (only first holds), c (only second)."""
    n = b + c
    if n == 0:
        return 1.0
    tail = sum(math.comb(n, x) for x in range(0, min(b, c) + 1)) / 2 ** n
    return min(1.0, 2 * tail)


def trial_row(base, screen, t):
    rows = get(f"{base}/api/trials/{t['id']}/episodes")["episodes"]
    done = t["state"] == "done"
    row = {"screen": screen, "trial_id": t["id"], "seed": t["seed"], "tactile": t["tactile"],
           "curriculum": t["curriculum"], "episodes": t["episodes"], "state": t["state"],
           "episodes_stored": len(rows)}
    if len(rows) >= 1000:
        row.update(lift_success_pct_901_1000=window(rows, 901, 1000, "lift_success_pct"),
                   contact_pct_901_1000=window(rows, 901, 1000, "contact_pct"),
                   rotations_901_1000=window(rows, 901, 1000, "rotations"),
                   first_hold_block=next((lo for lo in range(1, 1001, 50)
                                          if window(rows, lo, lo + 49, "lift_success_pct") >= HOLD_PCT), None))
        row["hold"] = row["lift_success_pct_901_1000"] >= HOLD_PCT
        try:
            rep = get(f"{base}/api/trials/{t['id']}/replays/1000")
            row["replay1000_lift_success_pct"] = rep["lift_success_pct"]
            row["replay1000_grasp_frames_pct"] = replay_grasp(rep)
            row["grasp"] = row["replay1000_grasp_frames_pct"] >= GRASP_SHARE_PCT
        except Exception as e:  # a replay missing is reported, not guessed
            row["replay1000_error"] = str(e)
    if t["episodes"] == 2000 and len(rows) >= 2000:
        for key, name in [("lift_success_pct", "lift_success_pct"), ("rotations", "rotations"),
                          ("contact_pct", "contact_pct"), ("cumulative_reward", "return")]:
            row[f"{name}_1901_2000"] = window(rows, 1901, 2000, key)
        # Around the switch (episode 1,000 -> 1,001): the learner's state in the 50 episodes
        # either side, and where lift success goes in the first 200 episodes after it.
        for key in ("value_loss", "approx_kl", "clip_frac", "entropy"):
            row[f"{key}_951_1000"] = window(rows, 951, 1000, key)
            row[f"{key}_1001_1050"] = window(rows, 1001, 1050, key)
        row["lift_success_pct_1001_1200"] = window(rows, 1001, 1200, "lift_success_pct")
        row["end_state"] = end_state(row)
    row["complete"] = done
    return row


def prefix_identity(base, sweeps):
    """For each seed in both H1 (full C1) and H1h (its first half alone): are the stored rows of
    episodes 1..min(stored) equal, every metric, value for value?"""
    def trials(prefix):
        ids = [s["id"] for s in sweeps if s["definition"]["name"].startswith(prefix)]
        return {t["seed"]: t for t in get(f"{base}/api/sweeps/{max(ids)}/trials")["trials"]} if ids else {}
    full, half = trials(SWEEPS["H1"]), trials(SWEEPS["H1h"])
    out = {}
    for seed in sorted(set(full) & set(half)):
        a = get(f"{base}/api/trials/{full[seed]['id']}/episodes")["episodes"]
        b = get(f"{base}/api/trials/{half[seed]['id']}/episodes")["episodes"]
        n = min(len(a), len(b), 1000)
        if n:
            out[seed] = {"episodes_compared": n, "identical": a[:n] == b[:n]}
    return out


def main():
    base = sys.argv[1].rstrip("/")
    out = sys.argv[2] if len(sys.argv) > 2 else "."
    sweeps = get(f"{base}/api/sweeps")["sweeps"]
    rows = []
    for screen, prefix in SWEEPS.items():
        # The newest sweep of that name (H3 was cancelled before it ran and resubmitted).
        ids = [s["id"] for s in sweeps if s["definition"]["name"].startswith(prefix)]
        if ids:
            for t in get(f"{base}/api/sweeps/{max(ids)}/trials")["trials"]:
                if t["state"] != "cancelled" or t.get("episodes_stored", 0) > 0:
                    rows.append(trial_row(base, screen, t))
    keys = []
    for r in rows:
        keys += [k for k in r if k not in keys]
    with open(f"{out}/trials.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)

    summary = {}
    for screen in SWEEPS:
        rs = [r for r in rows if r["screen"] == screen]
        firsts = [r for r in rs if "hold" in r]
        summary[screen] = {
            "trials": len(rs), "first_halves_done": len(firsts),
            "complete": all(r["complete"] for r in rs) and len(rs) > 0,
            "holds": sum(r["hold"] for r in firsts),
            "holds_with_grasp": sum(bool(r["hold"] and r.get("grasp")) for r in firsts),
            "mean_lift_success_pct_901_1000": mean([r["lift_success_pct_901_1000"] for r in firsts]),
        }
        ends = [r for r in rs if "lift_success_pct_1901_2000" in r]
        if ends:
            summary[screen]["mean_lift_success_pct_1901_2000"] = mean([r["lift_success_pct_1901_2000"] for r in ends])
    # Amendment 1's check: H1h's rows are H1's first 1,000 episodes, seed by seed.
    summary["h1_prefix_identity"] = prefix_identity(base, sweeps)
    h1 = summary.get("H1h", {})
    if h1.get("first_halves_done") == 20:
        summary["adoption_fisher_one_sided_p"] = fisher_one_sided(h1["holds"], 20, LIFT_NORM_HOLDS, LIFT_NORM_SEEDS)
        summary["target_18_of_20_met"] = h1["holds"] >= 18
    if summary.get("H3", {}).get("first_halves_done") == 20 and h1.get("first_halves_done") == 20:
        by = lambda s: {r["seed"]: r["hold"] for r in rows if r["screen"] == s and "hold" in r}
        a, b = by("H1h"), by("H3")
        only_h1 = sum(a[s] and not b[s] for s in a)
        only_h3 = sum(b[s] and not a[s] for s in a)
        summary["world_mcnemar"] = {"only_planar": only_h1, "only_joint_rows": only_h3,
                                    "p_two_sided": mcnemar_exact(only_h1, only_h3)}
    with open(f"{out}/summary.json", "w") as f:
        json.dump(summary, f, indent=1)
    with open(f"{out}/tables.md", "w") as f:
        f.write(markdown(rows))
    print(json.dumps(summary, indent=1))


def fmt(v, digits=1):
    if v in (None, ""):
        return "–"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return "–" if math.isnan(v) else f"{v:.{digits}f}"
    return str(v)


def markdown(rows):
    """Per-seed tables: the hold (every screen), and the second half where a trial has one."""
    out = []
    for screen in SWEEPS:
        rs = sorted((r for r in rows if r["screen"] == screen), key=lambda r: r["seed"])
        if not rs:
            continue
        out.append(f"### {screen}\n")
        out.append("| seed | state | lift success 901–1,000 % | hold | pad contact 901–1,000 % | first 50-episode block ≥ 85 % | replay at 1,000: lift % | frames with 2 pads in the band % |")
        out.append("|---|---|---|---|---|---|---|---|")
        for r in rs:
            out.append("| " + " | ".join(fmt(r.get(k)) for k in (
                "seed", "state", "lift_success_pct_901_1000", "hold", "contact_pct_901_1000",
                "first_hold_block", "replay1000_lift_success_pct", "replay1000_grasp_frames_pct")) + " |")
        ends = [r for r in rs if "lift_success_pct_1901_2000" in r]
        if ends:
            out.append("\nSecond half (lift + rotation):\n")
            out.append("| seed | lift success 1,001–1,200 % | lift success 1,901–2,000 % | turns per episode 1,901–2,000 | pad contact % | mean return 1,901–2,000 | end | value loss 951–1,000 → 1,001–1,050 | KL | clip fraction | entropy |")
            out.append("|---|---|---|---|---|---|---|---|---|---|---|")
            for r in ends:
                pair = lambda k, d=3: f"{fmt(r[k + '_951_1000'], d)} → {fmt(r[k + '_1001_1050'], d)}"
                out.append("| " + " | ".join([fmt(r["seed"]), fmt(r["lift_success_pct_1001_1200"]), fmt(r["lift_success_pct_1901_2000"]),
                                              fmt(r["rotations_1901_2000"], 2), fmt(r["contact_pct_1901_2000"]), fmt(r["return_1901_2000"], 0),
                                              r["end_state"], pair("value_loss", 4), pair("approx_kl"), pair("clip_frac", 2), pair("entropy", 2)]) + " |")
        out.append("")
    return "\n".join(out) + "\n"


if __name__ == "__main__":
    main()
