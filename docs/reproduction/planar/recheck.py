#!/usr/bin/env python3
"""The planar-lock re-check (docs/reproduction.md §3.1): per trial of the given sweeps, the lift
success of the last 100 episodes and the first 50-episode block at ≥ 90 %; per variant, the
distribution; and the two variants compared (Mann–Whitney U, Fisher's exact test on "holds",
last 100 ≥ 85 %). Reads a running coordinator; writes recheck.csv and recheck.json.

    python3 docs/reproduction/planar/recheck.py --server http://127.0.0.1:8091 --sweeps 1,2,3,4 --out docs/reproduction/planar
"""
import argparse, csv, io, json, os, statistics, urllib.request

from scipy.stats import fisher_exact, mannwhitneyu


def get(url):
    return urllib.request.urlopen(url).read().decode()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--server", required=True)
    ap.add_argument("--sweeps", required=True)
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    rows = []
    for sweep in a.sweeps.split(","):
        trials = json.loads(get(f"{a.server}/api/sweeps/{sweep}/trials"))["trials"]
        episodes = list(csv.DictReader(io.StringIO(get(f"{a.server}/api/sweeps/{sweep}/episodes.csv"))))
        for t in trials:
            eps = sorted((r for r in episodes if int(r["trial_id"]) == t["id"]), key=lambda r: int(r["episode"]))
            lift = [float(r["lift_success_pct"]) for r in eps]
            rot = [float(r["rotations"]) for r in eps]
            blocks = [statistics.mean(lift[i:i + 50]) for i in range(0, len(lift), 50)]
            first = next((50 * (i + 1) for i, b in enumerate(blocks) if b >= 90.0), None)
            rows.append({
                "sweep": int(sweep), "trial": t["id"], "variant": t["variant"], "seed": t["seed"], "state": t["state"],
                "episodes": len(eps), "last100_lift_pct": round(statistics.mean(lift[-100:]), 2) if lift else None,
                "last100_rotations": round(statistics.mean(rot[-100:]), 3) if rot else None, "first_block_at_90pct": first,
            })
    rows.sort(key=lambda r: (r["variant"], r["seed"]))
    os.makedirs(a.out, exist_ok=True)
    with open(os.path.join(a.out, "recheck.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    done = [r for r in rows if r["state"] == "done"]
    by = {}
    for r in done:
        by.setdefault(r["variant"], []).append(r["last100_lift_pct"])
    summary = {v: {"n": len(x), "mean": round(statistics.mean(x), 1), "median": round(statistics.median(x), 1),
                   "holds_ge_85": sum(1 for y in x if y >= 85.0), "below_10": sum(1 for y in x if y < 10.0)} for v, x in by.items()}
    if len(by) == 2:
        (va, xa), (vb, xb) = sorted(by.items())
        u = mannwhitneyu(xa, xb, alternative="two-sided")
        table = [[summary[va]["holds_ge_85"], len(xa) - summary[va]["holds_ge_85"]], [summary[vb]["holds_ge_85"], len(xb) - summary[vb]["holds_ge_85"]]]
        summary["comparison"] = {"variants": [va, vb], "mann_whitney_u": float(u.statistic), "mann_whitney_p": round(float(u.pvalue), 4),
                                 "fisher_holds_p": round(float(fisher_exact(table).pvalue), 4)}
    with open(os.path.join(a.out, "recheck.json"), "w") as f:
        json.dump(summary, f, indent=1)
    print(json.dumps(summary, indent=1))


if __name__ == "__main__":
    main()
