"""Shared test configuration: make the three Python packages importable from the source tree."""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
for package_dir in ("ltsc_control", "ltsc_ftsensor_sim", "ltsc_gui_bridge"):
    path = str(ROOT / package_dir)
    if path not in sys.path:
        sys.path.insert(0, path)
