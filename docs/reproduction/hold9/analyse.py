#!/usr/bin/env python3
"""Screen S9's tables (preregistration.md): ../screen.py on the sweep named "screen S9:…".

Usage: analyse.py URL [OUT_DIR].
"""

import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
import screen  # noqa: E402

if __name__ == "__main__":
    sys.argv = [sys.argv[0], sys.argv[1], "screen S9:", sys.argv[2] if len(sys.argv) > 2 else "."]
    screen.main()
