"""The Python API, as small as the command line: run a scenario and get its result.

>>> import tethered_uav as tu
>>> res = tu.run("C1", duration=20, set=["parameters.l=8"])     # doctest: +SKIP
>>> res["u_b"], res.meta["seed"], res.to_csv("out/C1.csv")      # doctest: +SKIP
"""
from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from . import closed_loop, config, scenarios
from .results import RunResult


ENGINES = ("compiled", "stepped")


def run(scenario: str | Path | config.ScenarioConfig = "C1", *, seed: int | None = None,
        duration: float | None = None, noise: bool | None = None, set: list[str] | None = None,  # noqa: A002
        progress: Callable[[float], None] | None = None, engine: str = "compiled") -> RunResult:
    """Simulate a scenario (a name, a TOML file or a loaded configuration) with ``--set``-style
    overrides (``"parameters.l=10"``); the result has named columns, metadata and writers.

    ``engine="compiled"`` runs the whole closed loop as compiled C (``closed_loop``);
    ``"stepped"`` steps the plant from Python and calls the DSVCS object every control period
    (``scenarios.simulate``: the path for a controller of your own). Both give the same run."""
    sc = scenario if isinstance(scenario, config.ScenarioConfig) else config.load(scenario, set)
    if engine == "compiled":
        r = closed_loop.simulate_compiled(sc, seed=seed, noise=noise, duration=duration, progress=progress)
        return scenarios.result(sc, r.plant, r.ctl, r.table, r.status, r.switches, engine)
    if engine == "stepped":
        plant, ctl, res = scenarios.simulate(sc, seed=seed, noise=noise, duration=duration, progress=progress)
        return scenarios.result(sc, plant, ctl, scenarios.table(plant, ctl, res), res.status, res.switches, engine)
    raise ValueError(f"unknown engine {engine!r}; known: {', '.join(ENGINES)}")


load_scenario = config.load
