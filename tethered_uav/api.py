"""The Python API, as small as the command line: run a scenario and get its result.

>>> import tethered_uav as tu
>>> res = tu.run("C1", duration=20, set=["parameters.l=8"])     # doctest: +SKIP
>>> res["u_b"], res.meta["seed"], res.to_csv("out/C1.csv")      # doctest: +SKIP
"""
from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from .control.base import ControllerFactory
from .io.results import RunResult
from .scenarios import config
from .scenarios import run as scenarios


def run(scenario: str | Path | config.ScenarioConfig = "C1", *, seed: int | None = None,
        duration: float | None = None, noise: bool | None = None, set: list[str] | None = None,  # noqa: A002
        progress: Callable[[float], None] | None = None, engine: str | None = None,
        controller: ControllerFactory | None = None, preset: str | None = None) -> RunResult:
    """Simulate a scenario (a name, a TOML file or a loaded configuration) with ``--set``-style
    overrides (``"parameters.l=10"``); the result has named columns, metadata and writers.

    ``engine="compiled"`` (the default) runs the whole closed loop with the DSVCS as compiled C
    (``sim.closed_loop``); ``"stepped"`` steps the plant from Python and calls the controller every
    control period. Both give the same run. ``controller(plant, sc)`` builds a controller of your
    own (``control.base.Controller``); it runs stepped. ``preset`` ("tuned", the default, "authors" or
    "paper"; ``scenarios.presets``) selects the plant variant, controller settings and sensor model.

    Bad arguments, scenario files and overrides raise ``tethered_uav.TetheredUAVError`` (see
    ``tethered_uav.errors``), one line naming the argument, file or key, before anything runs."""
    if set is not None and not isinstance(set, (list, tuple)):
        raise config.ConfigError(f"argument set: expected a list of 'KEY=VALUE' strings, got {set!r}")
    sets = list(set or [])
    keys = {a.partition("=")[0].strip() for a in sets if isinstance(a, str)}
    for name, value in (("seed", seed), ("duration", duration), ("noise", noise)):
        if value is not None and name in keys:
            raise config.ConfigError(f"argument {name}: {value!r} and set=['{name}=...'] both set it; give one")
    if preset is not None:
        if any(a.partition("=")[0].strip() == "preset" for a in sets if isinstance(a, str)):
            raise config.ConfigError(f"argument preset: {preset!r} and set=['preset=...'] both set the preset; give one")
        sets.insert(0, f"preset={preset!r}")
    if isinstance(scenario, config.ScenarioConfig):
        sc = config.from_data(config.override(scenario.data, sets), scenario.source) if sets else scenario
    else:
        sc = config.load(scenario, sets)
    return scenarios.run(sc, seed=seed, noise=noise, duration=duration, progress=progress, engine=engine,
                         controller=controller)


load_scenario = config.load
