#!/usr/bin/env python3
"""Replays each H1h trial's final policy (episode 1,000) in `waddington sim` and reports what
holds the ball: the finger-based grasp measure (`grasp_pct`, added after the screen was
registered: descriptive, not one of its rules), which parts of the hand carry the ball's
weight, and the deepest overlap of the ball with anything (is a bat physically sound?).

Usage: replay_contacts.py URL WADDINGTON_BINARY OUT_CSV. Evaluation reset: the replays' seed.
"""

import csv
import json
import re
import subprocess
import sys
import tempfile
import urllib.request

EVAL_SEED = 0x5EED


def get(url):
    with urllib.request.urlopen(url, timeout=120) as r:
        return r.read()


def main():
    base, binary, out = sys.argv[1].rstrip("/"), sys.argv[2], sys.argv[3]
    sweeps = json.loads(get(f"{base}/api/sweeps"))["sweeps"]
    sweep = max(s["id"] for s in sweeps if s["definition"]["name"].startswith("hold screen H1h:"))
    rows = []
    for t in json.loads(get(f"{base}/api/sweeps/{sweep}/trials"))["trials"]:
        with tempfile.TemporaryDirectory() as d:
            open(f"{d}/p.safetensors", "wb").write(get(f"{base}/api/trials/{t['id']}/policy.safetensors"))
            open(f"{d}/t.json", "wb").write(get(f"{base}/api/trials/{t['id']}"))
            run = subprocess.run([binary, "sim", "--controller", "policy", "--policy", f"{d}/p.safetensors",
                                  "--trial-spec", f"{d}/t.json", "--seed", str(EVAL_SEED), "--out", f"{d}/trace.csv"],
                                 capture_output=True, text=True, check=True)
            stats = dict(re.findall(r"(\w+)=([-\d.]+)", run.stderr.strip().splitlines()[-1]))
            trace = list(csv.DictReader(open(f"{d}/trace.csv")))
        band = [r for r in trace if 0.056 <= float(r["ball_z"]) <= 0.064]
        mean = lambda rs, k: sum(float(r[k]) for r in rs) / len(rs) if rs else float("nan")
        rows.append({
            "seed": t["seed"], "lift_success_pct": float(stats["lift_success_pct"]),
            "grasp_pct": float(stats["grasp_pct"]), "pad_contact_pct": float(stats["contact_pct"]),
            "mean_lift_mm": float(stats["mean_lift_mm"]), "rotations": float(stats["rotations"]),
            "in_band_force_palm_n": mean(band, "ball_from_palm_n"),
            "in_band_force_proximal_n": mean(band, "ball_from_proximal_n"),
            "in_band_force_distal_n": mean(band, "ball_from_distal_n"),
            "max_penetration_mm": max(float(r["ball_penetration_mm"]) for r in trace),
            "max_abs_ball_vz_m_s": max(abs(float(r["ball_vz"])) for r in trace),
        })
    rows.sort(key=lambda r: r["seed"])
    with open(out, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    for r in rows:
        print(" ".join(f"{k}={v:.2f}" if isinstance(v, float) else f"{k}={v}" for k, v in r.items()))


if __name__ == "__main__":
    main()
