"""The Python API, as small as the command line: run a scenario and get its result.

>>> import tethered_uav as tu
>>> res = tu.run("C1", duration=20, set=["parameters.l=8"])     # doctest: +SKIP
>>> res["u_b"], res.meta["seed"], res.to_csv("out/C1.csv")      # doctest: +SKIP
"""
from __future__ import annotations

import inspect
from collections.abc import Callable, Iterable
from pathlib import Path

from .control.base import ControllerFactory
from .io.results import RunResult
from .scenarios import cluster, config
from .scenarios import run as scenarios

_JOBS = config.Number(1, 256, integer=True)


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


def _one(kwargs: dict) -> RunResult:
    return run(**kwargs)


def run_many(runs: Iterable[dict], *, jobs: int = 1, dask: str | None = None) -> list[RunResult]:
    """A batch of runs (a parameter study): each item the keyword arguments of ``run``, e.g.
    ``{"scenario": "C2", "set": ["parameters.l=8"], "seed": 3}``; here, in ``jobs`` local processes, or on
    the workers of the Dask cluster at ``dask`` (tcp://HOST:PORT); the results in the items' order, the same
    wherever they ran. Every item's scenario and overrides are checked here before the first runs."""
    items = [dict(r) if isinstance(r, dict) else r for r in runs]
    for i, item in enumerate(items):
        if not isinstance(item, dict) or not isinstance(item.get("scenario", "C1"), (str, Path)):
            raise config.ConfigError(f"argument runs[{i}]: expected a dict of run()'s keyword arguments with a "
                                     f"scenario name or file, got {item!r}")
        unknown = set(item) - set(inspect.signature(run).parameters)
        if unknown:
            raise config.ConfigError(f"argument runs[{i}]: {sorted(unknown)[0]!r} is not an argument of run()")
        preset = [f"preset={item['preset']!r}"] if item.get("preset") is not None else []
        config.load(item.get("scenario", "C1"), preset + list(item.get("set") or []))
    jobs = _JOBS.check(jobs, "argument jobs")
    labels = [f"run {i} ({item.get('scenario', 'C1')})" for i, item in enumerate(items)]
    done: list[RunResult] = []
    try:
        done.extend(cluster.each(_one, items, labels, "the runs before it are the error's `done`", jobs, dask))
    except cluster.DaskLost as err:
        err.done = done
        raise
    return done
