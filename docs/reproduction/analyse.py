#!/usr/bin/env python3
"""The study core's claims, from the trials of several sweeps (docs/reproduction.md, §4).

The service's own summary tests one sweep at a time; the core was run as several sweeps (seed 1
and part of seed 2 first, on a build of commits 7958f3e–7ee44ea, the rest later, on builds that
give bit-identical trials — the first 100 episodes of a re-run trial matched the first run's
rows exactly). This script joins them:

    pip install scipy statsmodels pandas
    python3 docs/reproduction/analyse.py --server http://127.0.0.1:8080 --sweeps 4,5,6 \
        --earlier docs/reproduction/core/last100.json --out docs/reproduction/core2

It reads every finished trial's episodes 1,901–2,000 from the coordinator's API, writes the
joined per-trial table (`last100.json`) and the new trials' 50-episode block means
(`blocks50.csv`) to --out, and prints the tables of docs/reproduction.md §3–4 as markdown.
With --earlier-blocks (the earlier trials' blocks50.csv) it also draws the joined landscape,
`waddington.svg` (needs matplotlib): per tactile mode and curriculum, the mean over seeds of
(rotations, lift success) of the 50-episode blocks ending at episodes 250, 500, …, 2,000,
negative rotations drawn as 0 as in the paper's Fig. 2.
Statistics: one-way ANOVA of curriculum per tactile mode (scipy), two-way curriculum × tactile
ANOVA with interaction and partial η² (statsmodels, type II sums of squares), No-tactile −
3D-force paired by (curriculum, seed) (paired t). Every figure is of last-100-episode means.
"""
import argparse
import csv
import json
import os
import urllib.request

import pandas as pd
from scipy import stats
import statsmodels.api as sm
import statsmodels.formula.api as smf

METRICS = {"lift": "lift_success_pct", "mm": "mean_lift_mm", "rot": "rotations", "contact": "contact_pct"}


def get(server, path):
    with urllib.request.urlopen(server + path) as r:
        return json.load(r)


def trial_rows(server, sweeps):
    """Per finished trial: its factors, last-100 means and 50-episode blocks."""
    rows, blocks = {}, []
    for sweep in sweeps:
        trials = get(server, f"/api/sweeps/{sweep}/trials")
        trials = trials.get("trials", trials)
        for t in trials:
            if t["state"] != "done":
                continue
            eps = get(server, f"/api/trials/{t['id']}/episodes")
            eps = sorted(eps.get("episodes", eps), key=lambda e: e["episode"])
            last = eps[-1]["episode"]
            tail = [e for e in eps if e["episode"] > last - 100]
            row = {"sweep": sweep, "curriculum": t["curriculum"], "tactile": t["tactile"], "seed": t["seed"], "lr": t["lr_schedule"]}
            for key, col in METRICS.items():
                row[key] = sum(e[col] for e in tail) / len(tail)
            rows[f"s{sweep}-t{t['id']}"] = row
            for lo in range(1, last + 1, 50):
                b = [e for e in eps if lo <= e["episode"] < lo + 50]
                blocks.append({
                    "trial_id": t["id"], "curriculum": t["curriculum"], "tactile": t["tactile"], "seed": t["seed"],
                    "lr_schedule": t["lr_schedule"], "first_episode": lo, "last_episode": lo + len(b) - 1,
                    **{f"mean_{c}": round(sum(e[c] for e in b) / len(b), 4) for c in
                       ("cumulative_reward", "mean_lift_mm", "lift_success_pct", "rotations", "contact_pct", "entropy")},
                })
    return rows, blocks


COLOURS = {"C1": "#1f77b4", "C2": "#ff7f0e", "C3": "#2ca02c", "C4": "#d62728", "C5": "#9467bd"}
LABELS = {"C1": "C1 [L | L+R]", "C2": "C2 [R | L+R]", "C3": "C3 [L+R | L+R]", "C4": "C4 [L+R | R]", "C5": "C5 [L+R | L]"}


def landscape(blocks, path, profile="lift"):
    """Mean paths over seeds in (rotations, lift success), one panel per tactile mode."""
    import matplotlib
    matplotlib.use("svg")
    import matplotlib.pyplot as plt

    ends = list(range(250, 2001, 250))
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.6), sharex=True, sharey=True)
    for ax, (tactile, title) in zip(axes, [("none", "No-tactile"), ("3d", "3D force")]):
        for cur in sorted(COLOURS):
            g = blocks[(blocks["tactile"] == tactile) & (blocks["curriculum"] == cur)]
            g = g.drop_duplicates(["seed", "last_episode"])
            pts = g[g["last_episode"].isin(ends)].groupby("last_episode")[["mean_rotations", "mean_lift_success_pct"]].mean()
            if pts.empty:
                continue
            n = g["seed"].nunique()
            x, y = pts["mean_rotations"].clip(lower=0).values, pts["mean_lift_success_pct"].values
            ax.plot(x, y, "-", color=COLOURS[cur], lw=1.8, label=f"{LABELS[cur]} (n = {n})")
            for i in range(len(x) - 1):
                ax.annotate("", xy=(x[i + 1], y[i + 1]), xytext=(x[i], y[i]), arrowprops=dict(arrowstyle="->", color=COLOURS[cur], lw=1.4))
            ax.plot(x[0], y[0], "o", color=COLOURS[cur], ms=4)
            if 1000 in pts.index:
                sw = pts.loc[1000]
                ax.plot(max(sw["mean_rotations"], 0), sw["mean_lift_success_pct"], "D", color=COLOURS[cur], ms=6)
        ax.set_title(title)
        ax.set_xlabel("completed rotations per episode (50-episode block mean)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="upper right")
    axes[0].set_ylabel("lift success (% of steps in 21–29 mm)")
    fig.suptitle(f"Study core, {profile} profile, O1: mean over seeds at episodes 250, 500, …, 2,000 (diamond: the switch)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path)


def scheduler(blocks, rows, switch=1000, band=(21.0, 29.0)):
    """Claim (c): C5 No-tactile under each LR schedule: per seed, the first 50-episode block
    after the switch whose mean lift is in the band, and the last 100 episodes."""
    print("## (c) the scheduler comparison, C5 No-tactile\n")
    print("| LR schedule | seed | first 50-episode block after the switch in the band (episodes after the switch) | lift success, last 100 (%) | mean lift, last 100 (mm) |")
    print("|---|---|---|---|---|")
    c5 = blocks[(blocks["curriculum"] == "C5") & (blocks["tactile"] == "none")].drop_duplicates(["lr_schedule", "seed", "last_episode"])
    r = rows[(rows["curriculum"] == "C5") & (rows["tactile"] == "none")].drop_duplicates(["lr", "seed"])
    for lr in ("constant", "linear", "piecewise"):
        for seed in sorted(c5[c5["lr_schedule"] == lr]["seed"].unique()):
            g = c5[(c5["lr_schedule"] == lr) & (c5["seed"] == seed) & (c5["first_episode"] > switch)].sort_values("first_episode")
            hit = g[(g["mean_mean_lift_mm"] >= band[0]) & (g["mean_mean_lift_mm"] <= band[1])]
            when = f"{int(hit['last_episode'].iloc[0]) - switch}" if len(hit) else "never"
            t = r[(r["lr"] == lr) & (r["seed"] == seed)]
            last = f"{t['lift'].iloc[0]:.1f} | {t['mm'].iloc[0]:.1f}" if len(t) else "– | –"
            print(f"| {lr} | {seed} | {when} | {last} |")
    print()


def ablation_seed(blocks, variant_of):
    """Per ablation trial (1,000 episodes): the table's figures, from its 50-episode blocks."""
    out = []
    for tid, g in blocks.groupby("trial_id"):
        g = g.sort_values("first_episode")
        if g["last_episode"].max() < 1000:
            continue
        tail = g[g["first_episode"] > 900]
        hundreds = g.assign(h=(g["first_episode"] - 1) // 100).groupby("h")["mean_lift_success_pct"].mean()
        first = next((int(h + 1) * 100 for h, v in hundreds.items() if v >= 20.0), None)
        out.append({"variant": variant_of[tid], "seed": int(g["seed"].iloc[0]), "lift": tail["mean_lift_success_pct"].mean(),
                    "mm": tail["mean_mean_lift_mm"].mean(), "contact": tail["mean_contact_pct"].mean(),
                    "entropy": g["mean_entropy"].iloc[-1], "first": first})
    return out


def ablation(server, sweep, earlier_dir):
    """The ablation table, both seeds: the first run's seed 1 (its export) and `sweep`'s trials."""
    summary = json.load(open(os.path.join(earlier_dir, "summary.json")))
    rows = ablation_seed(pd.read_csv(os.path.join(earlier_dir, "blocks50.csv")), {f["trial_id"]: f["variant"] for f in summary["finals"]})
    trials = get(server, f"/api/sweeps/{sweep}/trials")
    trials = trials.get("trials", trials)
    new_blocks = []
    for t in trials:
        if t["state"] != "done":
            continue
        eps = get(server, f"/api/trials/{t['id']}/episodes")
        eps = eps.get("episodes", eps)
        for lo in range(1, 1001, 50):
            b = [e for e in eps if lo <= e["episode"] < lo + 50]
            new_blocks.append({"trial_id": t["id"], "seed": t["seed"], "first_episode": lo, "last_episode": lo + 49,
                               **{f"mean_{c}": sum(e[c] for e in b) / len(b) for c in ("mean_lift_mm", "lift_success_pct", "contact_pct", "entropy")}})
    if new_blocks:
        rows += ablation_seed(pd.DataFrame(new_blocks), {t["id"]: t["variant"] for t in trials})
    variant_table(pd.DataFrame(rows), "Ablation")


def lift_only_blocks(server, sweeps):
    """50-episode blocks of every finished 1,000-episode trial of `sweeps`, and their variants."""
    blocks, variant_of = [], {}
    for sweep in sweeps:
        trials = get(server, f"/api/sweeps/{sweep}/trials")
        for t in trials.get("trials", trials):
            if t["state"] != "done":
                continue
            variant_of[t["id"]] = t["variant"]
            eps = get(server, f"/api/trials/{t['id']}/episodes")
            eps = eps.get("episodes", eps)
            for lo in range(1, 1001, 50):
                b = [e for e in eps if lo <= e["episode"] < lo + 50]
                blocks.append({"trial_id": t["id"], "seed": t["seed"], "first_episode": lo, "last_episode": lo + 49,
                               **{f"mean_{c}": sum(e[c] for e in b) / len(b) for c in ("mean_lift_mm", "lift_success_pct", "contact_pct", "entropy")}})
    return pd.DataFrame(blocks), variant_of


def screen(server, sweeps):
    """The learner screen: variants of C1's lift-only half, joined over `sweeps`."""
    blocks, variant_of = lift_only_blocks(server, sweeps)
    variant_table(pd.DataFrame(ablation_seed(blocks, variant_of)), "Screen")


def variant_table(df, title):
    print(f"## {title}: C1's lift-only half, episodes 901–1,000, per seed and mean ± 95 % CI over seeds\n")
    print("| variant | lift success (%) | mean lift (mm) | contact (%) | entropy, episodes 951–1,000 (nats) | first 100-episode block ≥ 20 % lift | per seed: lift % |")
    print("|---|---|---|---|---|---|---|")
    for variant in dict.fromkeys(df["variant"]):
        g = df[df["variant"] == variant].sort_values("seed")

        def ci(col):
            m = g[col].mean()
            if len(g) < 2:
                return f"{m:.1f}"
            return f"{m:.1f} ± {stats.t.ppf(0.975, len(g) - 1) * g[col].std(ddof=1) / len(g) ** 0.5:.1f}"

        firsts = ", ".join(str(int(f)) if f == f and f is not None else "never" for f in g["first"])
        seeds = ", ".join(f"s{r.seed}: {r.lift:.1f}" for r in g.itertuples())
        print(f"| {variant} | {ci('lift')} | {ci('mm')} | {ci('contact')} | {ci('entropy')} | {firsts} | {seeds} |")
    print()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--server", default="http://127.0.0.1:8080")
    ap.add_argument("--sweeps", required=True, help="comma-separated sweep ids")
    ap.add_argument("--earlier", help="last100.json of earlier trials to join")
    ap.add_argument("--earlier-blocks", help="blocks50.csv of the earlier trials, for the joined landscape")
    ap.add_argument("--ablation-sweep", type=int, help="the ablation's sweep id (its seed 2), joined with --ablation-earlier")
    ap.add_argument("--ablation-earlier", default="docs/reproduction/ablation", help="the ablation's earlier export (summary.json, blocks50.csv)")
    ap.add_argument("--screen-sweeps", help="comma-separated sweep ids of a learner screen (variants of C1's lift-only half)")
    ap.add_argument("--profile", default="lift", help="the profile named in the landscape's title")
    ap.add_argument("--out", required=True)
    a = ap.parse_args()

    rows, blocks = trial_rows(a.server, [int(s) for s in a.sweeps.split(",")])
    if a.earlier:
        for k, r in json.load(open(a.earlier)).items():
            rows[f"earlier-t{k}"] = r
    os.makedirs(a.out, exist_ok=True)
    json.dump(rows, open(os.path.join(a.out, "last100.json"), "w"), indent=1, sort_keys=True)
    if blocks:
        with open(os.path.join(a.out, "blocks50.csv"), "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(blocks[0]))
            w.writeheader()
            w.writerows(blocks)

    if a.earlier_blocks or blocks:
        earlier = [pd.read_csv(a.earlier_blocks)] if a.earlier_blocks else []
        joined = pd.concat(earlier + [pd.DataFrame(blocks)], ignore_index=True)
        # Finished trials only (an earlier export may hold a trial that was still running).
        last = joined.groupby(["curriculum", "tactile", "seed", "lr_schedule"])["last_episode"].transform("max")
        joined = joined[last == 2000]
        landscape(joined[joined["lr_schedule"] == "constant"], os.path.join(a.out, "waddington.svg"), a.profile)
        scheduler(joined, pd.DataFrame(rows.values()))
    if a.ablation_sweep:
        ablation(a.server, a.ablation_sweep, a.ablation_earlier)
    if a.screen_sweeps:
        screen(a.server, [int(s) for s in a.screen_sweeps.split(",")])

    df = pd.DataFrame(rows.values())
    df = df[df["lr"] == "constant"]
    # One trial per (curriculum, tactile, seed): a cell run twice would be the same trial.
    df = df.drop_duplicates(["curriculum", "tactile", "seed"])
    print(f"trials: {len(df)}; seeds per cell:")
    print(df.pivot_table(index="curriculum", columns="tactile", values="seed", aggfunc="count").to_markdown())

    print("\n## Per cell: mean over seeds of each trial's last 100 episodes (± 95 % CI over seeds)\n")
    print("| tactile | curriculum | seeds | lift success (%) | mean lift (mm) | rotations per episode | contact (%) | per seed: lift % / turns |")
    print("|---|---|---|---|---|---|---|---|")
    for tactile in ("none", "3d"):
        for cur in sorted(df["curriculum"].unique()):
            g = df[(df["tactile"] == tactile) & (df["curriculum"] == cur)].sort_values("seed")
            if g.empty:
                continue

            def ci(col):
                m = g[col].mean()
                if len(g) < 2:
                    return f"{m:.1f}"
                half = stats.t.ppf(0.975, len(g) - 1) * g[col].std(ddof=1) / len(g) ** 0.5
                return f"{m:.1f} ± {half:.1f}"

            seeds = ", ".join(f"s{r.seed}: {r.lift:.0f} / {r.rot:.1f}" for r in g.itertuples())
            print(f"| {tactile} | {cur} | {len(g)} | {ci('lift')} | {ci('mm')} | {ci('rot')} | {ci('contact')} | {seeds} |")

    print("\n## (a) one-way ANOVA of curriculum, per tactile mode\n")
    for tactile, g in df.groupby("tactile"):
        for m in ("lift", "rot"):
            groups = [x[m].values for _, x in g.groupby("curriculum")]
            if all(len(x) >= 1 for x in groups) and sum(len(x) for x in groups) > len(groups):
                f, p = stats.f_oneway(*groups)
                print(f"- {tactile} {m}: F({len(groups) - 1}, {sum(len(x) for x in groups) - len(groups)}) = {f:.2f}, p = {p:.4f} (n = {len(g)})")

    print("\n## (a') two-way curriculum x tactile ANOVA\n")
    full = df.groupby(["curriculum", "tactile"]).size()
    interaction = bool((full >= 2).all() and len(full) == 10)
    for m in ("lift", "rot"):
        formula = f"{m} ~ C(curriculum) * C(tactile)" if interaction else f"{m} ~ C(curriculum) + C(tactile)"
        table = sm.stats.anova_lm(smf.ols(formula, data=df).fit(), typ=2)
        resid = table.loc["Residual", "sum_sq"]
        print(f"### {m} ({'with interaction' if interaction else 'additive'})\n")
        for term in table.index[:-1]:
            ss, dof, f, p = table.loc[term, ["sum_sq", "df", "F", "PR(>F)"]]
            print(f"- {term}: F({dof:.0f}, {table.loc['Residual', 'df']:.0f}) = {f:.2f}, p = {p:.4f}, partial eta^2 = {ss / (ss + resid):.3f}")
        print()

    print("## (b) No-tactile minus 3D-force, paired by (curriculum, seed)\n")
    wide = df.pivot_table(index=["curriculum", "seed"], columns="tactile", values=["lift", "rot"]).dropna()
    for m in ("lift", "rot"):
        d = wide[(m, "none")] - wide[(m, "3d")]
        t, p = stats.ttest_rel(wide[(m, "none")], wide[(m, "3d")])
        half = stats.t.ppf(0.975, len(d) - 1) * d.std(ddof=1) / len(d) ** 0.5
        print(f"- {m}: {d.mean():+.2f} ± {half:.2f} (95 % CI), t({len(d) - 1}) = {t:.2f}, p = {p:.4f}, {len(d)} pairs")
    print()
    print(wide.round(2).to_markdown())


if __name__ == "__main__":
    main()
