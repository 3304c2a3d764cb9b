#!/usr/bin/env python3
"""Draw a `waddington sim` trace (CSV) as an SVG: the ball's lift above its resting height with
the lift band (21–29 mm for O1), the turns it has made, and the palm's height.

    python3 docs/reproduction/trace.py trace.csv out.svg --radius-m 0.035 --title "..."
"""
import argparse
import csv
import math

import matplotlib

matplotlib.use("svg")
import matplotlib.pyplot as plt

ap = argparse.ArgumentParser()
ap.add_argument("csv")
ap.add_argument("svg")
ap.add_argument("--radius-m", type=float, default=0.035)
ap.add_argument("--desired-lift-mm", type=float, default=25.0)
ap.add_argument("--title", default="")
a = ap.parse_args()

rows = list(csv.DictReader(open(a.csv)))
t = [float(r["t"]) for r in rows]
lift_mm = [(float(r["ball_z"]) - a.radius_m) * 1000 for r in rows]
turns = [float(r["ball_theta"]) / (2 * math.pi) for r in rows]
palm_mm = [float(r["palm_z"]) * 1000 for r in rows]
in_band = sum(abs(z - a.desired_lift_mm) <= 4.0 for z in lift_mm) / len(rows) * 100

fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
ax1.axhspan(a.desired_lift_mm - 4, a.desired_lift_mm + 4, color="#2ca02c", alpha=0.2, label="lift band (±4 mm)")
ax1.plot(t, lift_mm, color="#1f77b4", lw=1.2, label=f"ball lift ({in_band:.1f} % of steps in the band)")
ax1.set_ylabel("ball lift (mm)")
ax1.legend(fontsize=8, loc="lower right")
ax1.grid(alpha=0.3)
ax2.plot(t, turns, color="#9467bd", lw=1.2, label="ball rotation (turns, + is rewarded)")
ax2b = ax2.twinx()
ax2b.plot(t, palm_mm, color="#7f7f7f", lw=0.8, ls="--", label="palm height (mm)")
ax2.set_ylabel("turns")
ax2b.set_ylabel("palm height (mm)")
ax2.set_xlabel("time (s)")
ax2.grid(alpha=0.3)
h1, l1 = ax2.get_legend_handles_labels()
h2, l2 = ax2b.get_legend_handles_labels()
ax2.legend(h1 + h2, l1 + l2, fontsize=8, loc="upper left")
fig.suptitle(a.title, fontsize=10)
fig.tight_layout()
fig.savefig(a.svg)
print(f"{a.svg}: {in_band:.1f} % of steps in the band, {turns[-1]:.2f} turns")
