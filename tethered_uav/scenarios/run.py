"""The paper's scenarios (C1, C2 of Section 4.2; E1-E7 of Section 4.4), their runs and results files.

A run writes ``DIR/NAME.csv`` with the columns, units and meanings of the authors' reference
file (``../shared/reference/C1.csv``) but in the paper's frame (z = 0 at mean sea level), one row
per control step (50 Hz), and ``DIR/NAME.json`` with the scenario, parameters, seed, package
version and how the run ended (``status``: "completed" once it reached its end time with every value
finite; ``warnings``: what a completed run did not do, e.g. never coupled, ``scenarios.outcome``).
The data computed before a validity stop are written too.
"""
from __future__ import annotations

import dataclasses
import os
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Callable

import numpy as np

from ..control import guidance
from ..control.base import Controller, ControllerFactory, build
from ..control.dsvcs import DSVCS
from ..control.handover import NMPCController
from ..control.nmpc import Settings as NMPCSettings
from ..control.references import Schedule
from ..io.results import RunResult
from ..model.compiled import file_stamp, memo_mode, memo_stamp
from ..model.generated import generated_dir
from ..sim import closed_loop
from ..sim.columns import finite_rows, table
from ..sim.lumped import STEPPED_REFUSAL, LumpedPlant
from ..sim.plant import Plant, Result
from ..version import __version__
from . import outcome, presets
from .config import ConfigError, ScenarioConfig, arguments, load

PACKAGE = Path(__file__).resolve().parents[1]       # the tethered_uav folder: its code and data

# The scenarios ship as TOML files (scenario_files/, see config.py). Their yaw damping of the buoy
# is fitted to the reference run: the skin-friction moment alone (MODEL.md) leaves a yaw mode of
# about 1.2 s period with a damping ratio near 0.05, absent from the authors' run; b66 = 2 N m s
# removes it and brings the buoy's path within 1% of theirs.
UnknownScenario = ConfigError


def scenario(name: str | Path, overrides: list[str] | None = None) -> ScenarioConfig:
    """A shipped scenario by name, or a TOML file, with ``--set``-style overrides."""
    return load(name, overrides)


def setup(sc: ScenarioConfig, seed: int | None = None, noise: bool | None = None, duration: float | None = None,
          params: dict | None = None) -> tuple[Plant, DSVCS, np.ndarray, np.ndarray, float]:
    """Plant, controller, initial state and actuators, and end time of a run from the reference's
    initial state (UAV at r = 3.5 m, alpha = 45 deg, yaw 45 deg; buoy at its draft, drifting with
    the water). Arguments given here override the scenario's own."""
    T_end = sc.duration if duration is None else duration
    kind = (lambda *a, **k: LumpedPlant(sc.tether, *a, **k)) if sc.tether["model"] == "lumped" else Plant
    plant = kind({**sc.params, **sc.settings["plant"], **(params or {})}, env=sc.env, system=sc.system,
                 coupling=sc.coupling, immersion=sc.immersion, strict=sc.strict, impact=sc.impact, hydro=sc.hydro)
    x0 = plant.state(alpha=np.pi / 4, r=3.5, psi_u=np.pi / 4)
    x0[plant.names.index("z_b")] = plant.floating_z_b(x0)
    x0[plant.names.index("x_b_d"):plant.names.index("x_b_d") + 3] = plant.aux(x0, 0.0)["U_water"]
    options = presets.controller_options(sc.settings)
    noise = sc.noise if noise is None else noise
    given = sorted(sc.data.get("sensors", {}))
    if given and not noise:
        raise ConfigError(f"{sc.source}: sensors.{given[0]}: the sensor errors are off (noise = false, or --no-noise), "
                          "so it would be ignored; drop it or turn the noise on")
    sensors = presets.sensor_spec(sc.settings, noise, 1.0 / options["dt"])
    schedule = sc.schedule
    if schedule.z_u_pull is None:          # 45 deg above the floating buoy (Sec. 4.2)
        schedule = dataclasses.replace(schedule, z_u_pull=x0[plant.names.index("z_b")] + plant.params["l"] * np.sin(np.pi / 4))
    ctl = DSVCS(plant, Schedule(schedule), t_end=T_end, sensors=sensors, seed=sc.seed if seed is None else seed,
                **options)
    hover = np.array([plant.params["m_u"] * plant.params["g"], 0, 0, 0])
    return plant, ctl, x0, hover, T_end


def simulate(name: str | Path | ScenarioConfig, seed: int | None = None, noise: bool | None = None,
             duration: float | None = None, params: dict | None = None,
             progress: Callable[[float], None] | None = None, controller: ControllerFactory | None = None
             ) -> tuple[Plant, Controller, Result]:
    """Run a scenario (a name, a TOML path or a loaded configuration) from Python, with the DSVCS
    or the controller that ``controller(plant, sc)`` builds."""
    sc = name if isinstance(name, ScenarioConfig) else scenario(name)
    plant, ctl, x0, hover, T_end = setup(sc, seed, noise, duration, params)
    path = guidance.from_table(sc.path, ctl.dt, (sc.env.U_1, sc.env.psi_1)) if sc.path else None
    if path is not None:
        ctl = guidance.Guided(ctl, path, ctl.schedule.p.t_couple)
    if controller is not None:
        ctl = build(controller, plant, sc)
    elif sc.control == "nmpc":
        ctl = NMPCController(ctl, NMPCSettings(**sc.nmpc), u_a0=hover, path=path)
    return plant, ctl, plant.run(x0, ctl, T_end, control_dt=ctl.dt, u_a0=hover, progress=progress)


def simulate_compiled(name: str | Path | ScenarioConfig, seed: int | None = None, noise: bool | None = None,
                      duration: float | None = None, params: dict | None = None, cache_dir: Path | None = None,
                      progress: Callable[[float], None] | None = None) -> closed_loop.Run:
    """``simulate`` through the compiled closed loop (``closed_loop.simulate``)."""
    sc = name if isinstance(name, ScenarioConfig) else scenario(name)
    plant, ctl, x0, hover, T_end = setup(sc, seed, noise, duration, params)
    return closed_loop.simulate(plant, ctl, x0, hover, T_end, cache_dir, progress,
                                memo(sc, seed, noise, duration, params) if memo_mode() != "off" else None)


def memo(sc: ScenarioConfig, *given) -> str | None:
    """What fixes ``setup``'s plant and controller, hence the compiled closed loop of a run (the key under which
    ``compiled.remembered`` finds its library): the package's files and generated model (``memo_stamp``), the
    whole scenario, setup's other arguments and the size and time of the files they name. None where their text
    is not exact."""
    with np.printoptions(threshold=sys.maxsize, floatmode="unique"):
        text = repr((sc, given))
    if " at 0x" in text:                    # an object printed by its address: not the same in another process
        return None
    named = sorted({os.path.abspath(v) for v in _strings((sc.data, sc.settings)) if os.path.isfile(v)})
    return "\n".join([memo_stamp(PACKAGE, generated_dir()), text, *(f"{path} {file_stamp(path)}" for path in named)])


def _strings(value) -> Iterator[str]:
    """The strings in nested dicts, lists and tuples."""
    if isinstance(value, str):
        yield value
    elif isinstance(value, dict):
        for v in value.values():
            yield from _strings(v)
    elif isinstance(value, (list, tuple)):
        for v in value:
            yield from _strings(v)


def result(sc: ScenarioConfig, plant: Plant, ctl, columns: dict[str, np.ndarray], status: str,
           switches: list[tuple[float, str]], engine: str, excursions: dict,
           arrays: dict[str, np.ndarray] | None = None) -> RunResult:
    """A run's columns, metadata and arrays (what NAME.csv, NAME.json and NAME_tether.npz hold; the arrays one
    entry per row), one row per OUTPUT_DT (a controller faster than 50 Hz is written at 50 Hz, as the
    reference), with the hull's excursions out of the water (``sim.hybrid.excursions``). A run is completed
    only if every value is finite: else it stops at the first non-finite row (``finite_rows``)."""
    stride = max(1, int(round(OUTPUT_DT / getattr(ctl, "dt", OUTPUT_DT))))
    columns = {k: v[::stride] for k, v in columns.items()}
    arrays = {k: v[::stride] for k, v in (arrays or {}).items()}
    n, why = finite_rows(columns)
    if why and status == "completed":
        t_bad = columns["t"][n]
        columns, status = {k: v[:n] for k, v in columns.items()}, why
        arrays = {k: v[:n] for k, v in arrays.items()}
        switches = [s for s in switches if s[0] < t_bad]
    meta = {"scenario": sc.name, "description": sc.description, "source": sc.source,
            "seed": getattr(ctl, "seed", None), "sensor_noise": getattr(getattr(ctl, "sensors", None), "enabled", None),
            "controller": type(ctl).__name__, "package_version": __version__, "status": status,
            "system": sc.system, "coupling": sc.coupling, "immersion": plant.immersion, "impact": plant.impact,
            "hydro": plant.hydro, "hydro_parameters": plant.hydro_params,
            "strict": plant.strict, "tether": sc.tether,
            "excursions": excursions, "duration": getattr(ctl, "t_end", sc.duration),
            "engine": engine, **({"rollout_opt": plant.rollout_opt, "memo": memo_mode()} if engine == "compiled" else {}),
            "preset": sc.preset, "settings": sc.settings,
            "switches": [[float(t), kind] for t, kind in switches], "parameters": plant.params,
            **_outcome(columns, sc, plant, ctl),
            **({"solver": ctl.solver_stats()} if hasattr(ctl, "solver_stats") else {}),
            **({"path": path_record(ctl)} if isinstance(getattr(ctl, "path", None) or getattr(ctl, "guidance", None),
                                                       guidance.Guidance) else {}),
            "environment": repr(sc.env), "scenario_file": sc.data, "frame": "z = 0 at mean sea level"}
    return RunResult(columns, meta, arrays)


def u1_limit(plant: Plant, ctl) -> float:
    """The thrust command's limit: the actuator's, or the controller's gains' if lower."""
    gains = getattr(getattr(ctl, "dsvcs", ctl), "gains", None)
    return float(min(plant.act[1], getattr(gains, "u1_max", np.inf)))


def _outcome(columns: dict[str, np.ndarray], sc: ScenarioConfig, plant: Plant, ctl) -> dict:
    """``warnings`` and ``thrust_at_limit_s`` of the results JSON (``scenarios.outcome``)."""
    limit = u1_limit(plant, ctl)
    dt = float(columns["t"][1] - columns["t"][0]) if len(columns["t"]) > 1 else 0.0
    return {"warnings": outcome.warnings(columns, sc.schedule.t_velocity, limit),
            "thrust_at_limit_s": round(float(outcome.thrust_at_limit(columns, limit).sum() * dt), 3)}


def path_record(ctl) -> dict:
    """The path and the guidance's log (cross-track error per period) for the results JSON."""
    g = ctl.path if isinstance(getattr(ctl, "path", None), guidance.Guidance) else ctl.guidance
    log = {k: [round(float(v), 4) for v in vals] for k, vals in g.log.items()}
    e, leg = np.array(g.log["e"]), np.array(g.log["leg"], bool)
    return {"points": g.path.points.round(4).tolist(), "legs": g.path.legs.astype(int).tolist(), "speed": g.speed,
            "lookahead": g.lookahead, "k_i": g.k_i, "current": list(g.current), "log": log,
            "cross_track_rms_legs": float(np.sqrt(np.mean(e[leg] ** 2))) if leg.any() else None,
            "cross_track_max_legs": float(np.max(np.abs(e[leg]))) if leg.any() else None}


ENGINES = ("compiled", "stepped")
OUTPUT_DT = 0.02        # s, the results files' row spacing (the reference's 50 Hz)


def run(sc: ScenarioConfig, seed: int | None = None, noise: bool | None = None, duration: float | None = None,
        progress: Callable[[float], None] | None = None, engine: str | None = None,
        controller: ControllerFactory | None = None) -> RunResult:
    """A scenario's run and its metadata (``api.run``): compiled by default, stepped from Python
    with a controller of your own."""
    own = controller is not None or sc.control != "dsvcs" or bool(sc.path)
    engine = engine if engine is not None else ("stepped" if own else "compiled")
    checked = arguments(seed=seed, duration=duration, noise=noise)
    seed, duration, noise = checked["seed"], checked["duration"], checked["noise"]
    if engine not in ENGINES:
        raise ConfigError(f"argument engine: unknown engine {engine!r}; known: {', '.join(ENGINES)}")
    for name, f, what in (("controller", controller, "controller(plant, sc)"), ("progress", progress, "progress(t)")):
        if f is not None and not callable(f):
            raise ConfigError(f"argument {name}: expected a callable {what}, got {f!r}")
    if engine == "stepped" and sc.tether["model"] == "lumped":      # before anything is built
        raise ConfigError(STEPPED_REFUSAL)
    if engine == "compiled":
        if own:
            raise ConfigError("argument engine: a controller of your own or the NMPC runs with engine='stepped'")
        r = simulate_compiled(sc, seed=seed, noise=noise, duration=duration, progress=progress)
        return result(sc, r.plant, r.ctl, r.table, r.status, r.switches, engine, r.excursions,
                      {"line": r.rows["line"]} if "line" in r.rows else None)
    plant, ctl, res = simulate(sc, seed=seed, noise=noise, duration=duration, progress=progress, controller=controller)
    return result(sc, plant, ctl, table(plant, ctl, res), res.status, res.switches, engine, res.excursions)
