"""The Python API, as small as the command line: run a scenario and get its result.

>>> import tethered_uav as tu
>>> res = tu.run("C1", duration=20, set=["parameters.l=8"])     # doctest: +SKIP
>>> res["u_b"], res.meta["seed"], res.to_csv("out/C1.csv")      # doctest: +SKIP
"""
from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from . import config, scenarios
from .results import RunResult


def run(scenario: str | Path | config.ScenarioConfig = "C1", *, seed: int | None = None,
        duration: float | None = None, noise: bool | None = None, set: list[str] | None = None,  # noqa: A002
        progress: Callable[[float], None] | None = None) -> RunResult:
    """Simulate a scenario (a name, a TOML file or a loaded configuration) with ``--set``-style
    overrides (``"parameters.l=10"``); the result has named columns, metadata and writers."""
    sc = scenario if isinstance(scenario, config.ScenarioConfig) else config.load(scenario, set)
    plant, ctl, res = scenarios.simulate(sc, seed=seed, noise=noise, duration=duration, progress=progress)
    return scenarios.result(sc, plant, ctl, res)


load_scenario = config.load
