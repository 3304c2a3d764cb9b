#!/usr/bin/env python3
"""Tables of a hold screen (C1's lift-only half, 1,000 episodes), read from the coordinator that ran it.

Usage: screen.py URL SWEEP_NAME_PREFIX OUT_DIR. Reads every trial of the sweep whose name starts
with SWEEP_NAME_PREFIX and writes OUT_DIR/trials.csv (one row per trial), OUT_DIR/blocks100.csv
(100-episode means per trial) and OUT_DIR/summary.json (per tactile mode: holds, grasps, floors,
the mean, the target and Fisher's p against `lift-norm`), and prints them. The rules are those
of the screens' pre-registrations (hold3/, hold4/). Standard library only.
"""

import csv
import json
import math
import sys
import urllib.request

HOLD_PCT = 85.0     # mean lift success over episodes 901-1,000 that counts as a hold
GRASP_PCT = 50.0    # mean grasp_pct over episodes 901-1,000 that counts as a grasp
FLOOR_CONTACT_PCT, FLOOR_LIFT_MM = 3.0, 1.0   # a trial that left the ball on the floor
TARGET_HOLDS = 18    # of 20 seeds, per tactile mode
LIFT_NORM_HOLDS, LIFT_NORM_SEEDS = 16, 30    # lift-norm's screen (docs/reproduction.md §3.1)
ACTION_DIM = 7      # the hand's actions: σ from the Gaussian's entropy
EPISODES = 1000


def get(url):
    with urllib.request.urlopen(url, timeout=120) as r:
        return json.load(r)


def mean(xs):
    xs = [x for x in xs if x is not None]
    return sum(xs) / len(xs) if xs else float("nan")


def window(rows, lo, hi, key):
    return mean([r.get(key) for r in rows if lo <= r["episode"] <= hi])


def sigma(entropy_nats):
    """Mean σ per action dimension of a diagonal Gaussian with this entropy."""
    return math.exp(entropy_nats / ACTION_DIM - 0.5 * math.log(2 * math.pi * math.e))


def wilson(k, n):
    """The Wilson 95 % interval of k successes in n, rounded to 4 places (scipy's binomtest)."""
    from scipy.stats import binomtest  # only the scripts that report an interval need scipy
    ci = binomtest(k, n).proportion_ci(method="wilson")
    return [round(ci.low, 4), round(ci.high, 4)]


def fisher_one_sided(a, n1, b, n2):
    """P(X >= a) for the first group's successes under the hypergeometric null (a of n1 vs b of n2)."""
    k, n = a + b, n1 + n2
    return sum(math.comb(n1, x) * math.comb(n2, k - x) for x in range(a, min(n1, k) + 1)) / math.comb(n, k)


def trial_row(t, rows):
    lift = window(rows, 901, 1000, "lift_success_pct")
    grasp = window(rows, 901, 1000, "grasp_pct")
    contact = window(rows, 901, 1000, "contact_pct")
    height = window(rows, 901, 1000, "mean_lift_mm")
    ent300, ent1000 = window(rows, 251, 300, "entropy"), window(rows, 951, 1000, "entropy")
    first = next((b for b in range(1, EPISODES, 50) if window(rows, b, b + 49, "lift_success_pct") >= HOLD_PCT), None)
    return {
        "tactile": t["tactile"], "seed": t["seed"], "state": t["state"], "episodes": len(rows),
        "lift_success_pct_901_1000": round(lift, 2), "grasp_pct_901_1000": round(grasp, 2),
        "contact_pct_901_1000": round(contact, 2), "mean_lift_mm_901_1000": round(height, 2),
        "hold": lift >= HOLD_PCT, "grasp": grasp >= GRASP_PCT,
        "floor": contact < FLOOR_CONTACT_PCT and height < FLOOR_LIFT_MM,
        "first_block_at_85": first,
        "entropy_251_300": round(ent300, 2), "sigma_251_300": round(sigma(ent300), 3),
        "entropy_951_1000": round(ent1000, 2), "sigma_951_1000": round(sigma(ent1000), 3),
        "approx_kl_951_1000": round(window(rows, 951, 1000, "approx_kl"), 4),
    }


def write_csv(path, rows):
    keys = list(dict.fromkeys(k for r in rows for k in r))
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)


def main():
    base, prefix, out = sys.argv[1].rstrip("/"), sys.argv[2], sys.argv[3]
    sweep = next(s for s in get(f"{base}/api/sweeps")["sweeps"] if s["name"].startswith(prefix))
    trials = get(f"{base}/api/sweeps/{sweep['id']}/trials")["trials"]
    table, blocks = [], []
    for t in trials:
        rows = get(f"{base}/api/trials/{t['id']}/episodes")["episodes"]
        if t["state"] != "done" or len(rows) < EPISODES:
            table.append({"tactile": t["tactile"], "seed": t["seed"], "state": t["state"], "episodes": len(rows)})
            continue
        table.append(trial_row(t, rows))
        for b in range(1, EPISODES + 1, 100):
            blocks.append({"tactile": t["tactile"], "seed": t["seed"], "first_episode": b, "last_episode": b + 99,
                           **{k: round(window(rows, b, b + 99, k), 4) for k in
                              ("lift_success_pct", "grasp_pct", "contact_pct", "mean_lift_mm", "entropy", "approx_kl", "clip_frac")}})
    table.sort(key=lambda r: (r["tactile"], r["seed"]))
    blocks.sort(key=lambda r: (r["tactile"], r["seed"], r["first_episode"]))
    write_csv(f"{out}/trials.csv", table)
    if blocks:
        write_csv(f"{out}/blocks100.csv", blocks)
    summary = {"sweep": sweep["name"], "trials": len(trials), "tactile": {}}
    for mode in sorted({r["tactile"] for r in table}):
        done = [r for r in table if r["tactile"] == mode and "hold" in r]
        holds = sum(r["hold"] for r in done)
        summary["tactile"][mode] = {
            "finished": len(done), "holds": holds, "holds_with_grasp": sum(r["hold"] and r["grasp"] for r in done),
            "floors": sum(r["floor"] for r in done),
            "mean_lift_success_pct_901_1000": round(mean([r["lift_success_pct_901_1000"] for r in done]), 2),
            "target_met": len(done) == 20 and holds >= TARGET_HOLDS,
            "fisher_p_vs_lift_norm": round(fisher_one_sided(holds, len(done), LIFT_NORM_HOLDS, LIFT_NORM_SEEDS), 4) if done else None,
        }
    none = summary["tactile"].get("none", {})
    summary["advances"] = bool(none.get("target_met")) and none.get("fisher_p_vs_lift_norm", 1) < 0.05
    with open(f"{out}/summary.json", "w") as f:
        json.dump(summary, f, indent=1)
    for r in table:
        print(r)
    print(json.dumps(summary, indent=1))


def main_both_modes(prefix):
    """A screen judged in both tactile modes (S9's rule, used by S9–S11): screen.py's tables for
    the sweep named PREFIX…, then `advances` = both modes meet the target and No-tactile beats
    lift-norm by Fisher's test. Usage of the caller: analyse.py URL [OUT_DIR]."""
    import os
    out = sys.argv[2] if len(sys.argv) > 2 else "."
    sys.argv = [sys.argv[0], sys.argv[1], prefix, out]
    main()
    path = os.path.join(out, "summary.json")
    with open(path) as f:
        summary = json.load(f)
    modes = summary["tactile"]
    both = all(modes.get(m, {}).get("target_met") for m in ("none", "3d"))
    summary["advances"] = both and modes.get("none", {}).get("fisher_p_vs_lift_norm", 1) < 0.05
    summary["rule"] = "both tactile modes >= 18 of 20 holds, and No-tactile one-sided Fisher p < 0.05 against lift-norm's 16 of 30"
    with open(path, "w") as f:
        json.dump(summary, f, indent=1)
    print("advances:", summary["advances"])


def main_stage(screen_id):
    """A screen run in stages, one tactile mode each (S12, S13): screen.py's tables for the sweep
    named "screen SCREEN_ID stage STAGE:…", judged by S9's rule for that stage's mode.
    Usage of the caller: analyse.py URL STAGE [OUT_DIR] (OUT_DIR: ./stageSTAGE)."""
    import os
    url, stage = sys.argv[1], sys.argv[2]
    out = sys.argv[3] if len(sys.argv) > 3 else os.path.join(".", f"stage{stage}")
    os.makedirs(out, exist_ok=True)
    sys.argv = [sys.argv[0], url, f"screen {screen_id} stage {stage}:", out]
    main()


if __name__ == "__main__":
    main()
