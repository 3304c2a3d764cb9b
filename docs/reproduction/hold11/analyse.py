#!/usr/bin/env python3
"""Screen S11's tables (preregistration.md): ../screen.py on the sweep named "screen S11:…", judged
by S9's rule for both tactile modes (screen.main_both_modes).

Usage: analyse.py URL [OUT_DIR].
"""

import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
import screen  # noqa: E402

if __name__ == "__main__":
    screen.main_both_modes("screen S11:")
