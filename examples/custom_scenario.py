"""A scenario of your own: copy a shipped TOML file, change it, run it.

Here C2's single wave is made higher and shorter, and the run's table is saved.

    python examples/custom_scenario.py OUT_DIR [DURATION]
"""
from __future__ import annotations

import sys
from pathlib import Path

import tethered_uav as tu
from tethered_uav.scenarios.config import FILES

out = Path(sys.argv[1] if len(sys.argv) > 1 else "out/custom")
duration = sys.argv[2] if len(sys.argv) > 2 else "30"
out.mkdir(parents=True, exist_ok=True)
text = (FILES / "C2.toml").read_text()
text = text.replace('name = "C2"', 'name = "steep_C2"').replace("A = 0.75", "A = 0.9").replace("T = 5.7", "T = 5.0")
path = out / "steep_C2.toml"
path.write_text(text)
res = tu.run(path, duration=float(duration), set=["seed=1"])
res.save(out)
print(f"{res.meta['scenario']}: {res.status}; seed {res.meta['seed']}; wrote {out}")
