"""The Section 4.4 sweep: E1-E5 with system S1, E6-E7 with S2, and the added drift of the waves; the cases
run in local processes or on a Dask cluster, with the same results."""
from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np

from ..errors import ConfigError
from ..io import compare
from ..io.results import RunResult
from . import cluster, config
from .run import run

CASES = ("E1", "E2", "E3", "E4", "E5", "E6", "E7")
WAVE_PAIRS = {"E3": "E2", "E5": "E4", "E7": "E6"}     # wave case -> the same current without waves


def case(name: str, seed: int | None = None, duration: float | None = None, strict: bool = False) -> RunResult:
    """One case's run (``strict``: stop when its buoy leaves the water), in a worker process or on a Dask
    worker; the command saves it."""
    return run(config.load(name, ["strict=true"] if strict else None), seed=seed, duration=duration)


def cases(one: Callable[[str], RunResult], jobs: int | None, dask: str | None) -> Iterator[RunResult]:
    """``one`` (``case`` with its settings bound) of every case in CASES, in that order, in ``jobs`` local
    processes (default 2) or on the workers of the Dask cluster at ``dask``."""
    if dask is not None and jobs is not None:
        raise ConfigError("sweep --jobs: the number of local processes; with --dask the cluster's workers run "
                          "the cases, so it would be ignored")
    yield from cluster.each(one, CASES, [f"case {n}" for n in CASES], "the cases before it are written",
                            2 if jobs is None else jobs, dask)


def added_drift(folder: Path) -> dict[str, float]:
    """Section 4.4: the distance between the buoy in each wave case and in its current-only case
    (E3 - E2, E5 - E4, E7 - E6), at the last time all of them reach, in m; ``"t"`` is that time."""
    cols = {n: compare.load_csv(folder / f"{n}.csv") for n in {*WAVE_PAIRS, *WAVE_PAIRS.values()}}
    t_c = min(c["t"][-1] for c in cols.values())
    at = {n: np.array([np.interp(t_c, c["t"], c["x_b"]), np.interp(t_c, c["t"], c["y_b"])]) for n, c in cols.items()}
    return {"t": float(t_c), **{k: float(np.linalg.norm(at[k] - at[v])) for k, v in WAVE_PAIRS.items()}}
