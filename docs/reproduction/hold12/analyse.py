#!/usr/bin/env python3
"""Screen S12's tables (preregistration.md): ../screen.py on one stage's sweep, judged by S9's rule
for that stage's tactile mode (>= 18 of 20 holds; for No-tactile also Fisher p < 0.05 against
lift-norm's 16 of 30), by screen.main_stage.

Usage: analyse.py URL STAGE [OUT_DIR]   (STAGE 1: No-tactile, 2: 3D-force).
"""

import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
import screen  # noqa: E402

if __name__ == "__main__":
    screen.main_stage("S12")
