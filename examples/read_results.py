"""Read a results folder written by ``tethered-uav run`` (NAME.csv + NAME.json) and summarise it.

    python examples/read_results.py out/C1
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from tethered_uav import RunResult

folder = Path(sys.argv[1] if len(sys.argv) > 1 else "out/C1")
res = RunResult.load(folder, next(folder.glob("*.json")).stem)
meta = res.meta
print(f"{meta['scenario']} (seed {meta['seed']}, version {meta['package_version']}): {meta['status']}")
print(f"  {len(res['t'])} rows to t = {res['t'][-1]:.2f} s; peak tension {np.max(res['T']):.1f} N; "
      f"buoy ends at ({res['x_b'][-1]:.1f}, {res['y_b'][-1]:.1f}) m")
