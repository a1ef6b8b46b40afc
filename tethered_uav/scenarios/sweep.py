"""The Section 4.4 sweep: E1-E5 with system S1, E6-E7 with S2, and the added drift of the waves."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..io import compare
from . import config
from .run import run

CASES = ("E1", "E2", "E3", "E4", "E5", "E6", "E7")
WAVE_PAIRS = {"E3": "E2", "E5": "E4", "E7": "E6"}     # wave case -> the same current without waves


def run_case(name: str, out: str | Path, seed: int | None = None, duration: float | None = None,
             strict: bool = False) -> tuple[str, str, dict, list[str]]:
    """Run one case (``strict``: stop when its buoy leaves the water) and write NAME.csv and
    NAME.json into out; returns (name, status, excursions, warnings)."""
    result = run(config.load(name, ["strict=true"] if strict else None), seed=seed, duration=duration)
    result.save(Path(out))
    return name, result.status, result.meta["excursions"], result.meta["warnings"]


def added_drift(folder: Path) -> dict[str, float]:
    """Section 4.4: the distance between the buoy in each wave case and in its current-only case
    (E3 - E2, E5 - E4, E7 - E6), at the last time all of them reach, in m; ``"t"`` is that time."""
    cols = {n: compare.load_csv(folder / f"{n}.csv") for n in {*WAVE_PAIRS, *WAVE_PAIRS.values()}}
    t_c = min(c["t"][-1] for c in cols.values())
    at = {n: np.array([np.interp(t_c, c["t"], c["x_b"]), np.interp(t_c, c["t"], c["y_b"])]) for n, c in cols.items()}
    return {"t": float(t_c), **{k: float(np.linalg.norm(at[k] - at[v])) for k, v in WAVE_PAIRS.items()}}
