#!/usr/bin/env python3
"""Screen S11's tables (preregistration.md): ../screen.py on the sweep named "screen S11:…", then
S11's rule (the same as S9's) for advancing: both tactile modes meet the target and No-tactile beats lift-norm.

Usage: analyse.py URL [OUT_DIR].
"""

import json
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
import screen  # noqa: E402

if __name__ == "__main__":
    out = sys.argv[2] if len(sys.argv) > 2 else "."
    sys.argv = [sys.argv[0], sys.argv[1], "screen S11:", out]
    screen.main()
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
