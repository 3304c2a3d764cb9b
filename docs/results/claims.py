#!/usr/bin/env python3
"""The claim table: the paper's claims (a)-(h) tested on the studies' trials, read from the
coordinator that ran them, by the tests fixed in claims-plan.md.

Usage: claims.py URL OUT_DIR [--core PREFIX] [--scheduler PREFIX] [--balls PREFIX]

URL is the coordinator; each PREFIX starts the name of a study's sweep (defaults: the names in
the studies' sweep.json files beside this script). Writes OUT_DIR/claims.md (one row per claim: the paper's
words, the test, the effect size with its interval, the p-value, the verdict) and
OUT_DIR/claims.json (every number behind it). A study with trials still running is reported
as such; its claims are "not decided" until it has finished. A study this coordinator does not
hold at all (its database was on another machine) keeps its rows from the committed
OUT_DIR/claims.json, marked as such; (h) then takes O1's final values from the core's committed
trials.csv (its last-100 means, rotations unclipped, so the balls' rotations are then unclipped
too and the clipped ordering is reported beside them).
Needs numpy and scipy (`pip install numpy scipy`).
"""

import argparse
import csv
import json
import math
import os
import urllib.request

import numpy as np
from scipy import stats

ALPHA = 0.05
LAST = 100
SWITCH = 1000  # episodes in the first phase of every fixed curriculum here
BAND_HALF_WIDTH_MM = 4.0
MARGIN = {"lift": 10.0, "rot": 1.0}  # (b)'s equivalence margins, fixed before the data
METRIC_NAME = {"lift": "lift success (%)", "rot": "rotations (turns per episode)"}
BOOTSTRAP = 2000
CURRICULA = ["C1", "C2", "C3", "C4", "C5"]
MODES = ["none", "3d"]
MODE_NAME = {"none": "No-tactile", "3d": "3D-force"}
Z975, Z95, Z80 = stats.norm.ppf(0.975), stats.norm.ppf(0.95), stats.norm.ppf(0.8)

SHORT_TEST = {
    "a": "one-way ANOVA per mode and metric, Holm",
    "a′": "two-way ANOVA, bootstrap of Δ partial η²",
    "b": "TOST per curriculum, paired",
    "c": "Wilcoxon, paired, one-sided, Holm",
    "d": "paired t, one-sided, Holm over 6",
    "e": "median saturation episode",
    "f": "paired t, one-sided, Holm over 2",
    "g": "paired t on the gap's change, one-sided, Holm over 2",
    "h": "Kendall's τ of orderings",
}
QUOTES = {
    "a": "the final endpoints for each curriculum differed significantly",
    "a′": "the order of reward (curriculum) greatly affects the progression of learning and the final "
    "performance, 3D tactile information was not consistently better than No-tactile information",
    "b": "learning with No-tactile information was comparable to the 3D-force information",
    "c": "it took 1,000 episodes for convergence with a constant learning rate, 450 episodes with a "
    "linear rate, and only 250 episodes with a piecewise linear rate",
    "d": "rewarding both lift and rotation during the first 1,000 episodes (C3, C4, and C5) improves "
    "rotating the ball at the end of learning (episode 2,000) better than when only rewarding rotation (C2)",
    "e": "the evolution of skills for each curriculum tended to saturate quickly within the first 250 "
    "episodes of the first and second phases of learning",
    "f": "3D-force information did produced more lifting than No-tactile in C1 at the end of learning. "
    "But this was reversed in C3",
    "g": "when switching the reward to only lift C5 or only rotation C4 at the end of the first learning "
    "phase, the 3D-force case makes up for lost ground and has endpoints similar to those for the No-tactile condition",
    "h": "a similar trend was observed across all configurations",
}


def finite(x):
    """x with every non-finite float as None (JSON has no infinity), tuples as lists."""
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        return float(x) if math.isfinite(x) else None
    if isinstance(x, dict):
        return {str(k): finite(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [finite(v) for v in x]
    return x


def get(url):
    with urllib.request.urlopen(url, timeout=600) as r:
        return json.load(r)


class Trial:
    """One finished trial's per-episode series (rotations clipped at 0 per episode)."""

    def __init__(self, listing, episodes):
        self.curriculum, self.tactile, self.object = listing["curriculum"], listing["tactile"], listing["object"]
        self.seed, self.lr_schedule = listing["seed"], listing["lr_schedule"]
        self.desired_lift_mm = listing["desired_lift_mm"]
        eps = sorted(episodes, key=lambda e: e["episode"])
        self.lift = np.array([e["lift_success_pct"] for e in eps], dtype=float)
        self.rot_raw = np.array([e["rotations"] for e in eps], dtype=float)
        self.rot = np.maximum(self.rot_raw, 0.0)
        self.mean_lift_mm = np.array([e["mean_lift_mm"] for e in eps], dtype=float)
        self.c_l = np.array([e["c_l"] for e in eps], dtype=float)
        self.c_r = np.array([e["c_r"] for e in eps], dtype=float)

    def series(self, metric):
        return self.lift if metric == "lift" else self.rot

    def window(self, metric, first, last):
        """Mean of `metric` over episodes first..=last (1-based)."""
        return float(self.series(metric)[first - 1 : last].mean())

    def final(self, metric):
        return self.window(metric, len(self.lift) - LAST + 1, len(self.lift))


class Study:
    def __init__(self, base, prefix):
        self.prefix, self.sweep, self.trials, self.unfinished, self.partial = prefix, None, [], 0, False
        sweep = next((s for s in get(f"{base}/api/sweeps")["sweeps"] if s["name"].startswith(prefix)), None)
        if sweep is None:
            return
        self.sweep = sweep
        for t in get(f"{base}/api/sweeps/{sweep['id']}/trials")["trials"]:
            if t["state"] != "done":
                self.unfinished += 1
                continue
            eps = get(f"{base}/api/trials/{t['id']}/episodes")["episodes"]
            self.trials.append(Trial(t, eps))

    @property
    def status(self):
        if getattr(self, "kept_status", None):
            return self.kept_status
        if self.sweep is None:
            return f"no sweep named “{self.prefix}…” on this coordinator"
        done = len(self.trials)
        tested = " (--partial: tested as if finished)" if self.partial and self.unfinished else ""
        return f"sweep {self.sweep['id']}, {done} of {done + self.unfinished} trials finished{tested}"

    @property
    def finished(self):
        return self.sweep is not None and (self.unfinished == 0 or self.partial) and bool(self.trials)

    def cell(self, **factors):
        """Trials matching `factors`, by seed."""
        return {t.seed: t for t in self.trials if all(getattr(t, k) == v for k, v in factors.items())}


def holm(ps):
    """Holm-adjusted p-values, in the given order."""
    order = sorted(range(len(ps)), key=lambda i: ps[i])
    adj, running = [0.0] * len(ps), 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (len(ps) - rank) * ps[i]))
        adj[i] = running
    return adj


def n_for_power(d):
    """Seeds per cell for 80 % power of a two-sided paired test at standardised effect d."""
    if not np.isfinite(d) or d == 0:
        return math.inf
    return math.ceil(((Z975 + Z80) / abs(d)) ** 2 + 2)


def n_for_power_anova(eta2, k):
    """Seeds per group for 80 % power of a one-way ANOVA over k groups at the observed η² (Cohen's f)."""
    if eta2 <= 0 or eta2 >= 1:
        return math.inf if eta2 <= 0 else 2
    f2 = eta2 / (1 - eta2)
    for n in range(2, 10_001):
        df1, df2 = k - 1, k * (n - 1)
        crit = stats.f.ppf(1 - ALPHA, df1, df2)
        if stats.ncf.sf(crit, df1, df2, f2 * k * n) >= 0.8:
            return n
    return math.inf


def one_sided_note(mean, n):
    """What an undecided one-sided test needs: seeds for 80 % power, or, when the observed
    effect points the other way, that more seeds would not help the claim."""
    return "observed in the opposite direction" if mean <= 0 else seeds_text(n)


def seeds_text(n):
    if not np.isfinite(n):
        return "not detectable at any number of seeds"
    return f"≈ {n} seeds per cell for 80 % power" + (" (more than the paper's 60: not detectable)" if n > 60 else "")


def reverse_note(tests, label, key="mean_difference"):
    """"; the reverse for …" naming the one-sided tests whose 95 % interval lies wholly on the
    other side of 0 (a claim contradicted there, not merely undecided)."""
    rev = [label(t) for t in tests if t["ci95"][1] < 0]
    return f"; the reverse (95 % interval below 0) for {', '.join(rev)}" if rev else ""


def fmt_p(p):
    return "< 0.0001" if p < 1e-4 else f"{p:.4f}"


def mean_ci(diffs, level=0.95):
    d = np.asarray(diffs, dtype=float)
    m = float(d.mean())
    if len(d) < 2:
        return m, (math.nan, math.nan)
    half = stats.t.ppf(0.5 + level / 2, len(d) - 1) * d.std(ddof=1) / math.sqrt(len(d))
    return m, (m - half, m + half)


def one_way(groups):
    """F test p-value and η² over a list of 1-D arrays."""
    allv = np.concatenate(groups)
    grand = allv.mean()
    ss_b = sum(len(g) * (g.mean() - grand) ** 2 for g in groups)
    ss_t = ((allv - grand) ** 2).sum()
    p = float(stats.f_oneway(*groups).pvalue)
    return p, float(ss_b / ss_t) if ss_t > 0 else 0.0


def two_way(table):
    """Balanced two-way ANOVA with interaction on table[c, t, seed]: partial η² of each factor,
    of the interaction, and their p-values."""
    nc, nt, n = table.shape
    grand = table.mean()
    mc, mt, mct = table.mean(axis=(1, 2)), table.mean(axis=(0, 2)), table.mean(axis=2)
    ss_c = n * nt * ((mc - grand) ** 2).sum()
    ss_t = n * nc * ((mt - grand) ** 2).sum()
    ss_ct = n * ((mct - mc[:, None] - mt[None, :] + grand) ** 2).sum()
    ss_e = ((table - mct[:, :, None]) ** 2).sum()
    df_e = nc * nt * (n - 1)
    out = {}
    for name, ss, df in (("curriculum", ss_c, nc - 1), ("touch", ss_t, nt - 1), ("interaction", ss_ct, (nc - 1) * (nt - 1))):
        f = (ss / df) / (ss_e / df_e) if ss_e > 0 else math.inf
        out[name] = {"partial_eta2": float(ss / (ss + ss_e)) if ss + ss_e > 0 else 0.0, "p": float(stats.f.sf(f, df, df_e))}
    return out


def core_table(core, metric, seeds):
    return np.array([[[core.cell(curriculum=c, tactile=m)[s].final(metric) for s in seeds] for m in MODES] for c in CURRICULA])


def complete_seeds(core):
    """Seeds finished in every curriculum × tactile cell of the core."""
    sets = [set(core.cell(curriculum=c, tactile=m)) for c in CURRICULA for m in MODES]
    return sorted(set.intersection(*sets)) if sets else []


def claim_a(core, seeds):
    tests = []
    for metric in ("lift", "rot"):
        for m in MODES:
            groups = [np.array([core.cell(curriculum=c, tactile=m)[s].final(metric) for s in seeds]) for c in CURRICULA]
            p, eta2 = one_way(groups)
            # Which curricula differ: paired by seed, Holm over the ten pairs.
            pairs = [(i, j) for i in range(5) for j in range(i + 1, 5)]
            pp = [float(stats.ttest_rel(groups[i], groups[j]).pvalue) if np.any(groups[i] != groups[j]) else 1.0 for i, j in pairs]
            differ = [f"{CURRICULA[i]}–{CURRICULA[j]}" for (i, j), q in zip(pairs, holm(pp)) if q < ALPHA]
            tests.append({"metric": metric, "tactile": m, "p": p, "eta2": eta2, "pairs_differing": differ,
                          "means": [float(g.mean()) for g in groups], "seeds_for_power": n_for_power_anova(eta2, 5)})
    for t, q in zip(tests, holm([t["p"] for t in tests])):
        t["p_holm"] = q
    held = {metric: any(t["p_holm"] < ALPHA for t in tests if t["metric"] == metric) for metric in ("lift", "rot")}
    verdict = "holds" if all(held.values()) else ("holds for " + ", ".join(METRIC_NAME[k] for k, v in held.items() if v) if any(held.values()) else "not decided at n = %d" % len(seeds))
    effect = "; ".join(
        f"{MODE_NAME[t['tactile']]} {METRIC_NAME[t['metric']]}: η² {t['eta2']:.2f}, p_Holm {fmt_p(t['p_holm'])}"
        + (f" (paired, Holm: {', '.join(t['pairs_differing'])})" if t["pairs_differing"] else " (no pair differs after Holm)")
        for t in tests
    )
    if verdict.startswith("not decided"):
        effect += "; " + "; ".join(f"{MODE_NAME[t['tactile']]} {t['metric']}: {seeds_text(t['seeds_for_power'])}" for t in tests)
    p = ", ".join(f"{t['tactile']} {t['metric']} {fmt_p(t['p_holm'])}" for t in tests)
    return {"tests": tests, "verdict": verdict, "effect": effect, "p": p, "test": "one-way ANOVA over C1–C5 per tactile mode and metric (4 tests, Holm); pairs by paired t-test, Holm over 10"}


def claim_a_prime(core, seeds):
    rng = np.random.default_rng(1)
    out = {}
    for metric in ("lift", "rot"):
        table = core_table(core, metric, seeds)
        est = two_way(table)
        diff = est["curriculum"]["partial_eta2"] - est["touch"]["partial_eta2"]
        boots = np.empty(BOOTSTRAP)
        n = table.shape[2]
        for b in range(BOOTSTRAP):
            idx = rng.integers(0, n, size=table.shape)  # seeds resampled within each cell
            resampled = np.take_along_axis(table, idx, axis=2)
            e = two_way(resampled)
            boots[b] = e["curriculum"]["partial_eta2"] - e["touch"]["partial_eta2"]
        lo, hi = np.percentile(boots, [2.5, 97.5])
        out[metric] = {**est, "difference": float(diff), "ci95": [float(lo), float(hi)]}
    held = [out[m]["ci95"][0] > 0 for m in ("lift", "rot")]
    verdict = "holds" if all(held) else ("holds for " + " and ".join(METRIC_NAME[m] for m, h in zip(("lift", "rot"), held) if h) if any(held) else "does not hold")
    effect = "; ".join(
        f"{METRIC_NAME[m]}: partial η² curriculum {out[m]['curriculum']['partial_eta2']:.2f} (p {fmt_p(out[m]['curriculum']['p'])}), "
        f"touch {out[m]['touch']['partial_eta2']:.2f} (p {fmt_p(out[m]['touch']['p'])}), interaction {out[m]['interaction']['partial_eta2']:.2f} "
        f"(p {fmt_p(out[m]['interaction']['p'])}); difference {out[m]['difference']:.2f} [{out[m]['ci95'][0]:.2f}, {out[m]['ci95'][1]:.2f}]"
        for m in ("lift", "rot")
    )
    return {"tests": out, "verdict": verdict, "effect": effect, "p": "in the effect column",
            "test": f"two-way ANOVA curriculum × touch with interaction; 95 % bootstrap interval of the difference of partial η² ({BOOTSTRAP} resamples of seeds within cells, generator seed 1)"}


def claim_b(core, seeds):
    cells, all_equiv = [], True
    for c in CURRICULA:
        none, three = core.cell(curriculum=c, tactile="none"), core.cell(curriculum=c, tactile="3d")
        for metric in ("lift", "rot"):
            d = np.array([none[s].final(metric) - three[s].final(metric) for s in seeds])
            m, (lo, hi) = mean_ci(d, level=0.90)
            margin = MARGIN[metric]
            sd = float(d.std(ddof=1))
            se = sd / math.sqrt(len(d))
            df = len(d) - 1
            p_tost = float(max(stats.t.sf((m + margin) / se, df), stats.t.cdf((m - margin) / se, df))) if se > 0 else (0.0 if abs(m) < margin else 1.0)
            equiv = -margin < lo and hi < margin
            need = math.inf if abs(m) >= margin or not np.isfinite(sd) else math.ceil(((Z95 + Z80) * sd / (margin - abs(m))) ** 2)
            cells.append({"curriculum": c, "metric": metric, "mean_none_minus_3d": m, "ci90": [lo, hi], "p_tost": p_tost, "equivalent": equiv, "seeds_for_power": need})
            all_equiv &= equiv
    verdict = "holds in every curriculum" if all_equiv else "equivalent in " + (", ".join(f"{x['curriculum']} {x['metric']}" for x in cells if x["equivalent"]) or "no cell")
    def undecided(x):
        if np.isfinite(x["seeds_for_power"]):
            return f" ({seeds_text(x['seeds_for_power'])})"
        return " (the observed difference is beyond the margin: not equivalent at any number of seeds unless it shrinks)"
    effect = "; ".join(f"{x['curriculum']} {x['metric']}: {x['mean_none_minus_3d']:+.1f} [{x['ci90'][0]:+.1f}, {x['ci90'][1]:+.1f}]"
                       + ("" if x["equivalent"] else undecided(x)) for x in cells)
    return {"tests": cells, "verdict": verdict, "effect": "None − 3D, mean and 90 % interval: " + effect,
            "p": "TOST p per cell: " + ", ".join(f"{x['curriculum']} {x['metric']} {fmt_p(x['p_tost'])}" for x in cells),
            "test": f"per curriculum, paired by seed, TOST on No-tactile − 3D-force; margins ±{MARGIN['lift']:.0f} points of lift success, ±{MARGIN['rot']:.1f} turn"}


def episodes_to_band(t):
    """Episodes after the switch until the 50-episode mean lift (episodes of the new phase only)
    is first within ±4 mm of the desired lift; the phase's length + 1 when it never is."""
    after = t.mean_lift_mm[SWITCH:]
    window = 50
    for e in range(window, len(after) + 1):
        if abs(after[e - window : e].mean() - t.desired_lift_mm) <= BAND_HALF_WIDTH_MM:
            return e, False
    return len(after) + 1, True


def claim_c(core, sched):
    if not (core.finished and sched.finished):
        return None
    runs = {"constant": core.cell(curriculum="C5", tactile="none", object="O1")}
    for s in ("linear", "piecewise"):
        runs[s] = sched.cell(curriculum="C5", tactile="none", lr_schedule=s)
    seeds = sorted(set.intersection(*(set(r) for r in runs.values())))
    times = {s: {seed: episodes_to_band(runs[s][seed]) for seed in seeds} for s in runs}
    tests = []
    for other in ("constant", "linear"):
        d = np.array([times["piecewise"][s][0] - times[other][s][0] for s in seeds], dtype=float)
        p = float(stats.wilcoxon(d, alternative="less").pvalue) if np.any(d != 0) else 1.0
        sd = d.std(ddof=1)
        tests.append({"against": other, "median_difference": float(np.median(d)), "mean_difference": float(d.mean()), "p": p,
                      "seeds_for_power": n_for_power(d.mean() / sd if sd > 0 else math.inf)})
    for t, q in zip(tests, holm([t["p"] for t in tests])):
        t["p_holm"] = q
    held = all(t["p_holm"] < ALPHA and t["median_difference"] < 0 for t in tests)
    med = {s: float(np.median([times[s][x][0] for x in seeds])) for s in times}
    never = {s: sum(times[s][x][1] for x in seeds) for s in times}
    verdict = "holds" if held else f"not decided at n = {len(seeds)}"
    effect = (f"median episodes to the band after the switch: constant {med['constant']:.0f}, linear {med['linear']:.0f}, piecewise {med['piecewise']:.0f} "
              f"(never in the band: {never['constant']}, {never['linear']}, {never['piecewise']} of {len(seeds)}; counted as 1,001); "
              + "; ".join(f"piecewise − {t['against']}: median {t['median_difference']:+.0f}" + ("" if held else f" ({seeds_text(t['seeds_for_power'])})") for t in tests))
    return {"tests": tests, "times": {s: {str(k): v[0] for k, v in times[s].items()} for s in times}, "verdict": verdict, "effect": effect,
            "p": "; ".join(f"vs {t['against']} p_Holm {fmt_p(t['p_holm'])}" for t in tests),
            "test": "C5 No-tactile, per trial the episodes after the switch until the 50-episode mean lift of the new phase is within ±4 mm of the desired lift; piecewise against constant and linear, paired by seed, one-sided Wilcoxon signed-rank, Holm over 2"}


def claim_d(core, seeds):
    tests = []
    for m in MODES:
        c2 = core.cell(curriculum="C2", tactile=m)
        for c in ("C3", "C4", "C5"):
            other = core.cell(curriculum=c, tactile=m)
            d = np.array([other[s].final("rot") - c2[s].final("rot") for s in seeds])
            mean, ci = mean_ci(d)
            p = float(stats.ttest_1samp(d, 0.0, alternative="greater").pvalue) if d.std() > 0 else (0.0 if mean > 0 else 1.0)
            tests.append({"curriculum": c, "tactile": m, "mean_difference": mean, "ci95": ci, "p": p,
                          "seeds_for_power": n_for_power(mean / d.std(ddof=1) if d.std() > 0 else math.inf)})
    for t, q in zip(tests, holm([t["p"] for t in tests])):
        t["p_holm"] = q
    per_mode = {m: all(t["p_holm"] < ALPHA for t in tests if t["tactile"] == m) for m in MODES}
    verdict = "holds in " + " and ".join(MODE_NAME[m] for m in MODES if per_mode[m]) if any(per_mode.values()) else f"not decided at n = {len(seeds)}"
    verdict += reverse_note(tests, lambda t: f"{MODE_NAME[t['tactile']]} {t['curriculum']}")
    effect = "; ".join(f"{MODE_NAME[t['tactile']]} {t['curriculum']} − C2: {t['mean_difference']:+.2f} [{t['ci95'][0]:+.2f}, {t['ci95'][1]:+.2f}] turns"
                       + ("" if t["p_holm"] < ALPHA else f" ({one_sided_note(t['mean_difference'], t['seeds_for_power'])})") for t in tests)
    return {"tests": tests, "verdict": verdict, "effect": effect, "p": ", ".join(f"{t['tactile']} {t['curriculum']} {fmt_p(t['p_holm'])}" for t in tests),
            "test": "final rotations, C3/C4/C5 − C2 paired by seed, per tactile mode, one-sided t-test (6 tests, Holm)"}


def saturation_episode(t, metric, first, last):
    """Episode of the phase (1-based) at which the trailing 50-episode mean (within the phase) of
    `metric` first reaches 90 % of its mean over the phase's last 100 episodes; None when the
    skill was never learnt in the phase (below 5 % success or 0.5 turns at its end)."""
    x = t.series(metric)[first - 1 : last]
    end = x[-LAST:].mean()
    if end < (5.0 if metric == "lift" else 0.5):
        return None
    csum = np.concatenate([[0.0], np.cumsum(x)])
    for e in range(1, len(x) + 1):
        lo = max(0, e - 50)
        if (csum[e] - csum[lo]) / (e - lo) >= 0.9 * end:
            return e
    return len(x)


def claim_e(core):
    groups = {}
    for t in core.trials:
        # Phases from the rows' reward weights: episodes 1-1,000 and 1,001-2,000. C4's and C5's
        # first phases are C3's rows (the same computation, forked): counted once, as "C3–C5".
        for phase, (first, last) in enumerate(((1, SWITCH), (SWITCH + 1, len(t.lift))), start=1):
            if phase == 1 and t.curriculum in ("C4", "C5"):
                continue
            label = "C3–C5" if phase == 1 and t.curriculum == "C3" else t.curriculum
            for metric, weight in (("lift", t.c_l[first - 1]), ("rot", t.c_r[first - 1])):
                if weight <= 0:
                    continue
                groups.setdefault((label, phase, metric), []).append(saturation_episode(t, metric, first, last))
    rows = []
    for (c, phase, metric), eps in sorted(groups.items()):
        learnt = [e for e in eps if e is not None]
        q = np.percentile(learnt, [25, 50, 75]).tolist() if learnt else [math.nan] * 3
        rows.append({"curriculum": c, "phase": phase, "metric": metric, "trials": len(eps), "never_learnt": len(eps) - len(learnt),
                     "median": q[1], "iqr": [q[0], q[2]], "saturated_within_250": bool(learnt) and q[1] <= 250})
    ok = [r for r in rows if r["median"] == r["median"]]
    held = sum(r["saturated_within_250"] for r in ok)
    verdict = "holds" if held == len(ok) and ok else f"holds in {held} of {len(ok)} curriculum × phase × skill groups"
    # A group whose median is the phase's first few episodes was at its end level already.
    carried = sum(r["saturated_within_250"] and r["median"] <= 5 for r in ok)
    if carried and held < len(ok):
        rest = [r["median"] for r in ok if not r["saturated_within_250"]]
        verdict += (f" ({carried} of them already at their end level when the phase began, median episode ≤ 5; "
                    f"the other {len(rest)} saturate at medians {min(rest):.0f}–{max(rest):.0f})")
    effect = "; ".join(f"{r['curriculum']} phase {r['phase']} {r['metric']}: {r['median']:.0f} [{r['iqr'][0]:.0f}–{r['iqr'][1]:.0f}]"
                       + (f", {r['never_learnt']} of {r['trials']} never learnt" if r["never_learnt"] else "") for r in rows)
    return {"tests": rows, "verdict": verdict, "effect": "median [IQR] episode of the phase: " + effect, "p": "descriptive",
            "test": "per trial and phase, the first episode at which the 50-episode mean of each rewarded skill reaches 90 % of its mean over the phase's last 100 episodes; median ≤ 250 holds (both tactile modes pooled)"}


def claim_f(core, seeds):
    tests = []
    for c, (hi, lo) in (("C1", ("3d", "none")), ("C3", ("none", "3d"))):
        a, b = core.cell(curriculum=c, tactile=hi), core.cell(curriculum=c, tactile=lo)
        d = np.array([a[s].final("lift") - b[s].final("lift") for s in seeds])
        mean, ci = mean_ci(d)
        p = float(stats.ttest_1samp(d, 0.0, alternative="greater").pvalue) if d.std() > 0 else (0.0 if mean > 0 else 1.0)
        tests.append({"curriculum": c, "direction": f"{hi} − {lo}", "mean_difference": mean, "ci95": ci, "p": p,
                      "seeds_for_power": n_for_power(mean / d.std(ddof=1) if d.std() > 0 else math.inf)})
    for t, q in zip(tests, holm([t["p"] for t in tests])):
        t["p_holm"] = q
    held = [t["p_holm"] < ALPHA for t in tests]
    verdict = "holds" if all(held) else ("holds for " + ", ".join(t["curriculum"] for t, h in zip(tests, held) if h) if any(held) else f"not decided at n = {len(seeds)}")
    verdict += reverse_note(tests, lambda t: t["curriculum"])
    effect = "; ".join(f"{t['curriculum']} {t['direction'].replace('3d', '3D').replace('none', 'None')}: {t['mean_difference']:+.1f} [{t['ci95'][0]:+.1f}, {t['ci95'][1]:+.1f}] points"
                       + ("" if t["p_holm"] < ALPHA else f" ({one_sided_note(t['mean_difference'], t['seeds_for_power'])})") for t in tests)
    return {"tests": tests, "verdict": verdict, "effect": effect, "p": ", ".join(f"{t['curriculum']} {fmt_p(t['p_holm'])}" for t in tests),
            "test": "final lift success, paired by seed: 3D − None in C1, None − 3D in C3, one-sided t-tests, Holm over 2"}


def claim_g(core, seeds):
    tests = []
    for c, metric in (("C4", "rot"), ("C5", "lift")):
        none, three = core.cell(curriculum=c, tactile="none"), core.cell(curriculum=c, tactile="3d")
        early = np.array([none[s].window(metric, SWITCH + 1, SWITCH + 100) - three[s].window(metric, SWITCH + 1, SWITCH + 100) for s in seeds])
        late = np.array([none[s].final(metric) - three[s].final(metric) for s in seeds])
        d = early - late
        mean, ci = mean_ci(d)
        p = float(stats.ttest_1samp(d, 0.0, alternative="greater").pvalue) if d.std() > 0 else 1.0
        tests.append({"curriculum": c, "metric": metric, "gap_early": float(early.mean()), "gap_late": float(late.mean()),
                      "shrink": mean, "ci95": ci, "p": p, "seeds_for_power": n_for_power(mean / d.std(ddof=1) if d.std() > 0 else math.inf)})
    for t, q in zip(tests, holm([t["p"] for t in tests])):
        t["p_holm"] = q
    held = [t["p_holm"] < ALPHA for t in tests]
    verdict = "holds" if all(held) else ("holds for " + ", ".join(t["curriculum"] for t, h in zip(tests, held) if h) if any(held) else f"not decided at n = {len(seeds)}")
    verdict += reverse_note(tests, lambda t: t["curriculum"])
    unit = {"lift": "points", "rot": "turns"}
    effect = "; ".join(f"{t['curriculum']} {METRIC_NAME[t['metric']]}: None − 3D gap {t['gap_early']:+.2f} at 1,001–1,100, {t['gap_late']:+.2f} at 1,901–2,000; "
                       f"3D-force gains {t['shrink']:+.2f} [{t['ci95'][0]:+.2f}, {t['ci95'][1]:+.2f}] {unit[t['metric']]}"
                       + (" (3D-force was not behind at 1,001–1,100)" if t["gap_early"] <= 0 else "")
                       + ("" if t["p_holm"] < ALPHA else f" ({one_sided_note(t['shrink'], t['seeds_for_power'])})") for t in tests)
    return {"tests": tests, "verdict": verdict, "effect": effect, "p": ", ".join(f"{t['curriculum']} {fmt_p(t['p_holm'])}" for t in tests),
            "test": "per curriculum, paired by seed, the None − 3D gap in the second phase's only rewarded skill (C4: rotations, C5: lift) at episodes 1,001–1,100 against 1,901–2,000; one-sided t-test that 3D-force gains (the gap falls), Holm over 2"}


def core_csv_finals(path):
    """(curriculum, tactile, seed) -> {"lift", "rot"}: the last-100 means of the core's committed
    trials.csv (rotations there are not clipped per episode)."""
    with open(path) as f:
        return {(r["curriculum"], r["tactile"], int(r["seed"])): {"lift": float(r["lift_success_pct_last100"]), "rot": float(r["rotations_last100"])}
                for r in csv.DictReader(f) if r["object"] == "O1" and r["state"] == "done"}


def claim_h(core, balls, core_csv):
    """Per ball, C1, C3, C5 ordered by mean final value; O1 from the core on this coordinator,
    or from its committed trials.csv (then rotations are unclipped for every ball alike)."""
    if not balls.finished or not (core.finished or (core.sweep is None and os.path.isfile(core_csv))):
        return None
    seeds = sorted({t.seed for t in balls.trials})
    from_csv = core.sweep is None
    o1 = core_csv_finals(core_csv) if from_csv else None
    unclipped_rot = lambda t: float(np.mean(t.rot_raw[-LAST:]))

    def means(obj, metric, clipped=not from_csv):
        out = []
        for c in ("C1", "C3", "C5"):
            if obj == "O1" and from_csv:
                vals = [o1[(c, m, s)][metric] for m in MODES for s in seeds]
            else:
                src = core if obj == "O1" else balls
                ts = [t for t in src.trials if t.object == obj and t.curriculum == c and t.seed in seeds]
                vals = [t.final(metric) if metric == "lift" or clipped else unclipped_rot(t) for t in ts]
            out.append(float(np.mean(vals)))
        return out

    rows = []
    for obj in ("O2", "O3", "O4"):
        for metric in ("lift", "rot"):
            ref, mine = means("O1", metric), means(obj, metric)
            row = {"object": obj, "metric": metric, "tau": float(stats.kendalltau(ref, mine).statistic), "means_C1_C3_C5": mine, "o1_means": ref}
            if from_csv and metric == "rot":
                clipped = means(obj, metric, clipped=True)
                row["means_C1_C3_C5_clipped"] = clipped
                row["same_order_clipped"] = bool(np.array_equal(np.argsort(clipped), np.argsort(mine)))
            rows.append(row)
    held = all(r["tau"] == 1.0 for r in rows)
    verdict = "holds (descriptive)" if held else f"holds in {sum(r['tau'] == 1.0 for r in rows)} of {len(rows)} ball × metric orderings (descriptive)"
    source = "the core's committed trials.csv, rotations unclipped for every ball" if from_csv else "the core"
    effect = "; ".join(f"{r['object']} {r['metric']}: τ {r['tau']:+.2f}" for r in rows) + f" (O1 from {source}, seeds {seeds[0]}–{seeds[-1]}, both tactile modes pooled)"
    test = "per ball, the ordering of C1, C3, C5 by mean final lift and by mean final rotations; Kendall's τ against O1's"
    if from_csv:
        same = all(r["same_order_clipped"] for r in rows if r["metric"] == "rot")
        test += ("; O1's values are the last-100 means of the core's trials.csv (rotations not clipped per episode), so the balls' "
                 f"rotations are unclipped too; clipped per episode, O2–O4's rotation orderings are {'the same' if same else 'not all the same'}")
    return {"tests": rows, "verdict": verdict, "effect": effect, "p": "descriptive (no test at 3 seeds)", "test": test}


def sweep_name(study):
    """The name in docs/results/STUDY/sweep.json (the study's definition as run)."""
    with open(os.path.join(os.path.dirname(os.path.abspath(__file__)), study, "sweep.json")) as f:
        return json.load(f)["name"]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("url")
    ap.add_argument("out")
    ap.add_argument("--core", default=sweep_name("core-o1"))
    ap.add_argument("--scheduler", default=sweep_name("scheduler"))
    ap.add_argument("--balls", default=sweep_name("balls"))
    ap.add_argument("--core-folder", default="core-o1", help="the core's folder under OUT_DIR, whose committed trials.csv (h) falls back on")
    ap.add_argument("--partial", action="store_true", help="test the finished trials of unfinished studies too (to check the script; not for the page)")
    args = ap.parse_args()
    base = args.url.rstrip("/")
    core, sched, balls = Study(base, args.core), Study(base, args.scheduler), Study(base, args.balls)
    if args.partial:
        for study in (core, sched, balls):
            study.partial = True
    seeds = complete_seeds(core)
    rows = {}
    if core.finished:
        rows["a"] = claim_a(core, seeds)
        rows["a′"] = claim_a_prime(core, seeds)
        rows["b"] = claim_b(core, seeds)
        rows["d"] = claim_d(core, seeds)
        rows["e"] = claim_e(core)
        rows["f"] = claim_f(core, seeds)
        rows["g"] = claim_g(core, seeds)
    rows["c"] = claim_c(core, sched)
    rows["h"] = claim_h(core, balls, os.path.join(args.out, args.core_folder, "trials.csv"))
    pending = {"c": sched, "h": balls}
    # A study this coordinator does not hold keeps the rows and status of the committed table.
    committed_path = os.path.join(args.out, "claims.json")
    committed = json.load(open(committed_path)) if os.path.isfile(committed_path) else {"claims": {}, "studies": {}}
    kept = set()
    for study, name, keys in ((core, "core", ("a", "a′", "b", "d", "e", "f", "g")), (sched, "scheduler", ("c",))):
        if study.sweep is None and committed["studies"].get(name):
            for key in keys:
                if committed["claims"].get(key):
                    rows[key] = committed["claims"][key]
                    kept.add(key)
            study.kept_status = committed["studies"][name] + " (on the coordinator that ran it; rows from the committed claims.json)"
    if core.sweep is None and committed.get("seeds"):
        seeds = committed["seeds"]
    lines = [
        "# The claim table",
        "",
        "Written by `claims.py` from the coordinator's API; the tests are those of "
        "[claims-plan.md](claims-plan.md). Final values are the means of episodes 1,901–2,000 of each "
        "trial (rotations clipped at 0 per episode).",
        "",
        f"- O1 core: {core.status}; {len(seeds)} seeds complete in every cell ({', '.join(map(str, seeds))}).",
        f"- Scheduler comparison: {sched.status}.",
        f"- Four balls: {balls.status}.",
        "",
        "| claim | the paper | test | effect size (interval) | p | verdict |",
        "|---|---|---|---|---|---|",
    ]
    for key in ("a", "a′", "b", "c", "d", "e", "f", "g", "h"):
        r = rows.get(key)
        if r is None:
            study = pending.get(key, core)
            why = "its study is not on this coordinator" if study.sweep is None else "its study has not finished"
            lines.append(f"| ({key}) | “{QUOTES[key]}” | — | — | — | not decided: {why} ({study.status}) |")
        else:
            lines.append(f"| ({key}) | “{QUOTES[key]}” | {SHORT_TEST[key]} | {r['effect']} | {r['p']} | **{r['verdict']}** |")
    lines += ["", "## The tests in full", ""]
    lines += [f"- ({key}) {rows[key]['test']}." for key in ("a", "a′", "b", "c", "d", "e", "f", "g", "h") if rows.get(key)]
    with open(f"{args.out}/claims.md", "w") as f:
        f.write("\n".join(lines) + "\n")
    with open(f"{args.out}/claims.json", "w") as f:
        json.dump(finite({"seeds": seeds, "studies": {"core": core.status, "scheduler": sched.status, "balls": balls.status}, "claims": rows}), f, indent=1)
    print(f"claims.md, claims.json -> {args.out} ({core.status}; {sched.status}; {balls.status})")


if __name__ == "__main__":
    main()
