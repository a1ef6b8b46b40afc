"""Scenarios as TOML files: loading, validation and ``--set`` overrides by dotted name.

A scenario file (see ``scenario_files/*.toml``) has the top-level keys of ``SCHEMA``; every
value is checked for its key and declared kind (type; for a number its range with its reason,
``scenarios.ranges``), and a bad file gives one ``ConfigError`` line that names the file and the
key. The same kinds check the command line's options (``option``) and the API's arguments
(``arguments``), so a key added to ``SCHEMA`` is checked everywhere (a number without a range is
a KeyError at import). ``load`` also refuses overrides that would be ignored (a key given twice,
``--set nmpc.*`` while the DSVCS tows, ``--set parameters.K`` or a ``--config`` file's ``[parameters] K``
where a plant table sets K; ``scenarios.run.setup``: ``[sensors]`` with the sensor errors off); the
schedule's distances follow the plant's tether length and must lie within it. The relations between parameters are
checked by ``parameters.validate`` when the plant is built.
"""
from __future__ import annotations

import argparse
import copy
import dataclasses
import difflib
import functools
import json
import tomllib
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ..control import guidance
from ..control.nmpc import Settings as NMPCSettings
from ..control.nmpc import Weights as NMPCWeights
from ..control.references import ScheduleC1Params
from ..errors import ConfigError
from ..io.results import NAME as _NAME
from ..model.environment import Environment, Waves
from ..model.generated import generated_dir
from ..model.parameters import SYSTEMS, TABLE1
from ..model.radiation_memory import HYDRO
from ..model.radiation_memory import SYSTEMS as BEM_SYSTEMS
from ..sim.hybrid import IMMERSIONS, IMPACTS
from . import presets, ranges, tether
from .ranges import MAX_DURATION, Number

FILES = Path(__file__).parent / "files"

DURATION = Number(0.0, MAX_DURATION, above=True, unit="seconds",
                  why="a run keeps about 4 kB per 20 ms control step: 10^4 s are about 2 GB")
SEED = Number(0, 2**64 - 1, integer=True)
_ORDER = Number(1, 10, integer=True)
NAME = "name"                         # an identifier: it becomes a file name


def _numeric(defaults: dict, table: dict[str, Number]) -> dict[str, Any]:
    """The kinds of a table's keys: bool and str as they are, every number its range (KeyError: a
    number without one)."""
    return {k: type(v) if isinstance(v, (bool, str)) else table[k] for k, v in defaults.items()}


_SCHEDULE = {f.name: ("filter" if f.name.endswith("_filter") else ranges.SCHEDULE[f.name])
             for f in dataclasses.fields(ScheduleC1Params)}
_NMPC = {f.name: f.default for f in dataclasses.fields(NMPCSettings) if f.name not in ("weights", "torque_max")}
SCHEMA: dict[str, Any] = {
    "name": NAME, "description": str, "duration": DURATION, "system": str, "coupling": str,
    "immersion": str, "impact": str, "hydro": str, "strict": bool, "seed": SEED, "noise": bool, "preset": str,
    "plant": ranges.PARAMETERS,
    "controller": _numeric(presets.CONTROLLER, ranges.CONTROLLER),
    "sensors": _numeric(presets.SENSORS, ranges.SENSORS),
    "environment": {"current_speed": ranges.ENVIRONMENT["current_speed"],
                    "current_heading": ranges.ENVIRONMENT["current_heading"],
                    "wind": ("pair", ranges.ENVIRONMENT["wind"]), "waves": "waves"},
    "parameters": ranges.PARAMETERS,     # the hull's wetting is the plant's mode
    "schedule": _SCHEDULE,
    "control": str,                       # the towing controller: "dsvcs" or "nmpc" ([controller]: the DSVCS's options)
    "nmpc": {**_numeric(_NMPC, ranges.NMPC),
             "weights": {f.name: ranges.NMPC_WEIGHT for f in dataclasses.fields(NMPCWeights)}},
    "path": {"kind": str, "start": ("pair", ranges.PATH["coordinate"]), "center": ("pair", ranges.PATH["coordinate"]),
             "points": "points", **{k: v for k, v in ranges.PATH.items() if k != "coordinate"}},
    "tether": {"model": str, "line": str, "integrator": str, **ranges.TETHER},   # scenarios.tether: rigid or lumped
}
# the [path] keys of each kind (besides kind, speed, lookahead and k_i): a key of another kind would be ignored
PATH_KEYS = {"waypoints": ("points",), "lawnmower": ("legs", "length", "spacing", "lead_in", "start"),
             "circle": ("center", "radius", "turns")}
CONTROLLERS = ("dsvcs", "nmpc")
_WAVE = ranges.WAVES


@dataclasses.dataclass(frozen=True)
class ScenarioConfig:
    """One scenario, validated: what ``scenarios.simulate`` needs to run it."""
    name: str
    description: str
    duration: float
    system: str
    coupling: str
    seed: int
    noise: bool
    env: Environment
    params: dict        # overrides of the system's parameters (Table 1 plus SYSTEMS[system])
    schedule: ScheduleC1Params
    source: str
    data: dict          # the validated TOML content (with overrides), for results files
    immersion: str = "wetted"   # sim.hybrid.IMMERSIONS: the hull's hydrodynamics out of the water
    strict: bool = False        # stop when the buoy leaves the water (32), as the paper's model
    preset: str = presets.DEFAULT
    settings: dict = dataclasses.field(default_factory=lambda: presets.resolve(presets.DEFAULT))  # presets.resolve
    control: str = "dsvcs"          # "nmpc": the DSVCS couples, control.handover's NMPC tows
    nmpc: dict = dataclasses.field(default_factory=dict)    # control.nmpc.Settings overrides
    path: dict = dataclasses.field(default_factory=dict)    # a world-frame buoy path (control.guidance)
    impact: str = "plastic"     # sim.hybrid.IMPACTS: the rule at the tether's snap
    tether: dict = dataclasses.field(default_factory=lambda: {"model": "rigid"})    # scenarios.tether.resolve
    hydro: str = "table1"       # model.radiation_memory.HYDRO: (19)'s radiation damping, or Cummins' memory from the BEM table


def _suggest(key: str, known) -> str:
    close = difflib.get_close_matches(key, list(known), n=1)
    return f" (did you mean {close[0]!r}?)" if close else f" (known: {', '.join(known)})"


def check(value: Any, kind: Any, where: str) -> Any:
    """Check one value against its schema kind; returns it normalised (numbers as float, integers
    as int, filters as (order, omega_n, zeta or None))."""
    if isinstance(kind, dict):
        if not isinstance(value, dict):
            raise ConfigError(f"{where}: expected a table, got {type(value).__name__}")
        out = {}
        for k, v in value.items():
            if k not in kind:
                raise ConfigError(f"{where}.{k}: unknown key{_suggest(k, kind)}".lstrip("."))
            out[k] = check(v, kind[k], f"{where}.{k}".lstrip("."))
        return out
    if kind in (int, float):                          # plain types: any finite value of them
        kind = Number(integer=kind is int)
    if isinstance(kind, Number):
        return kind.check(value, where)
    if kind is NAME:
        if not (isinstance(value, str) and _NAME.fullmatch(value)):
            raise ConfigError(f"{where}: expected an identifier (letters, digits, _ and -, starting with a letter "
                              f"or digit, at most 64 characters: it names the results files), got {value!r}")
        return value
    if kind in (str, bool):
        if type(value) is not kind:
            raise ConfigError(f"{where}: expected {kind.__name__}, got {value!r}")
        return value
    if isinstance(kind, tuple) and kind[0] == "pair":
        if not (isinstance(value, list) and len(value) == 2):
            raise ConfigError(f"{where}: expected two numbers [x, y], got {value!r}")
        return [check(v, kind[1], where) for v in value]
    if kind == "points":
        if not (isinstance(value, list) and 2 <= len(value) <= ranges.MAX_POINTS):
            raise ConfigError(f"{where}: expected 2 to {ranges.MAX_POINTS} [x, y] points, got "
                              f"{value!r:.80}")
        points = [check(v, ("pair", ranges.PATH["coordinate"]), f"{where}[{i}]") for i, v in enumerate(value)]
        for i in range(1, len(points)):
            if points[i] == points[i - 1]:
                raise ConfigError(f"{where}[{i}]: the same point as {where}[{i - 1}] (a segment of zero length "
                                  "has no direction)")
        return points
    if kind == "filter":
        if not (isinstance(value, (list, tuple)) and len(value) in (2, 3)):
            raise ConfigError(f"{where}: expected [order, omega_n] or [order, omega_n, zeta], got {value!r}")
        if len(value) == 3 and value[2] is None:        # (order, omega_n, None) of validated data
            value = value[:2]
        order = check(value[0], _ORDER, f"{where} order")
        omega, *zeta = (check(v, ranges.FILTER[n], f"{where} {n}") for v, n in zip(value[1:], ("omega_n", "zeta")))
        return (order, omega, zeta[0] if zeta else None)        # None: critically damped
    if kind == "waves":
        if not isinstance(value, list):
            raise ConfigError(f"{where}: expected an array of wave tables, got {value!r}")
        if len(value) > _max_waves():
            raise ConfigError(f"{where}: {len(value)} waves, the generated model holds at most {_max_waves()}")
        waves = [check(w, _WAVE, f"{where}[{i}]") for i, w in enumerate(value)]
        for i, w in enumerate(waves):
            missing = set(_WAVE) - set(w)
            if missing:
                raise ConfigError(f"{where}[{i}]: missing {', '.join(sorted(missing))}")
        return waves
    raise AssertionError(kind)


@functools.cache
def _max_waves() -> int:
    """The wave components the generated model holds (its manifest's ``n_waves``)."""
    return int(json.loads((generated_dir() / "manifest.json").read_text())["n_waves"])


def arguments(**values: Any) -> dict[str, Any]:
    """Keyword arguments of a run (``seed``, ``duration``, ``noise``, ...) checked by the kinds of
    their ``SCHEMA`` keys (None: the scenario's own); one ConfigError line names the argument."""
    return {k: None if v is None else check(v, SCHEMA[k], f"argument {k}") for k, v in values.items()}


def option(kind: Any) -> Callable[[str], Any]:
    """An argparse ``type``: the option's text parsed (an int or a float for a Number) and checked
    by ``kind``; argparse names the option in its one-line error."""
    def parse(text: str) -> Any:
        try:
            value = (int(text) if kind.integer else float(text)) if isinstance(kind, Number) else text
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {kind.describe()}, got {text!r}") from None
        try:
            return check(value, kind, "")
        except ConfigError as err:
            raise argparse.ArgumentTypeError(str(err).removeprefix(": ")) from None
    return parse


def _parse_value(text: str, where: str) -> Any:
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text                     # a bare word is a string (e.g. --set system=S1)


def override(data: dict, assignments: list[str]) -> dict:
    """Apply ``key.sub=value`` assignments (TOML values) to a copy of the scenario data."""
    if isinstance(assignments, str) or not all(isinstance(a, str) for a in assignments):
        raise ConfigError(f"set: expected a list of 'KEY=VALUE' strings, got {assignments!r}")
    out, given = copy.deepcopy(data), {}
    for a in assignments:
        key, sep, text = a.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ConfigError(f"--set {a!r}: expected key=value, e.g. parameters.l=10")
        if key in given:
            raise ConfigError(f"--set {key}: given twice ({given[key]!r}, then {a!r}); give each key once")
        given[key] = a
        *path, last = key.split(".")
        node, kind = out, SCHEMA
        for part in path:
            if part in kind and not isinstance(kind[part], dict):
                raise ConfigError(f"--set {key}: {part!r} is a value, not a table")
            if part not in kind:
                tables = [k for k, v in kind.items() if isinstance(v, dict)]
                raise ConfigError(f"--set {key}: unknown key {part!r}{_suggest(part, tables)}")
            kind = kind[part]
            node = node.setdefault(part, {})
        if last not in kind:
            raise ConfigError(f"--set {key}: unknown key {last!r}{_suggest(last, kind)}")
        node[last] = _parse_value(text.strip(), key)
    return out


def from_data(data: dict, source: str) -> ScenarioConfig:
    """Validate scenario data (as read from TOML) and build its configuration."""
    try:
        d = check(data, SCHEMA, "")
    except ConfigError as err:
        raise ConfigError(f"{source}: {err}") from None
    for key in ("name", "duration"):
        if key not in d:
            raise ConfigError(f"{source}: missing key {key!r}")
    system = d.get("system", "table1")
    if system not in SYSTEMS:
        raise ConfigError(f"{source}: system {system!r} is unknown (known: {', '.join(SYSTEMS)})")
    coupling = d.get("coupling", "paper")
    if coupling not in ("paper", "full"):
        raise ConfigError(f"{source}: coupling {coupling!r} is unknown (known: paper, full)")
    preset = d.get("preset", presets.DEFAULT)
    immersion = d.get("immersion", presets.PRESETS[preset].immersion if preset in presets.PRESETS else "wetted")
    if immersion not in IMMERSIONS:
        raise ConfigError(f"{source}: immersion {immersion!r} is unknown (known: {', '.join(IMMERSIONS)})")
    impact = d.get("impact", presets.PRESETS[preset].impact if preset in presets.PRESETS else "plastic")
    if impact not in IMPACTS:
        raise ConfigError(f"{source}: impact {impact!r} is unknown (known: {', '.join(IMPACTS)})")
    hydro = d.get("hydro", "table1")
    if hydro not in HYDRO:
        raise ConfigError(f"{source}: hydro {hydro!r} is unknown (known: {', '.join(HYDRO)})")
    if hydro == "bem" and system not in BEM_SYSTEMS:
        raise ConfigError(f"{source}: hydro = 'bem' needs a committed BEM table, and system {system!r} has none "
                          f"(committed: {', '.join(BEM_SYSTEMS)})")
    e = d.get("environment", {})
    waves = e.get("waves", [])
    env = Environment(Waves(tuple(w["A"] for w in waves), tuple(w["T"] for w in waves),
                            tuple(w["psi"] for w in waves), tuple(w["sigma"] for w in waves)),
                      U_1=e.get("current_speed", 0.0), psi_1=e.get("current_heading", 0.0),
                      wind=tuple(e.get("wind", (0.0, 0.0))))
    control = d.get("control", "dsvcs")
    if control not in CONTROLLERS:
        raise ConfigError(f"{source}: control {control!r} is unknown (known: {', '.join(CONTROLLERS)})")
    try:
        nmpc = NMPCSettings(**d.get("nmpc", {}))    # checked whichever controller runs, so a typo shows at once
    except ValueError as err:
        raise ConfigError(f"{source}: {err}") from None
    step = nmpc.horizon / (nmpc.N * nmpc.substeps)
    if step > ranges.NMPC_STEP:
        raise ConfigError(f"{source}: nmpc.horizon / (nmpc.N * nmpc.substeps) = {step:g} s: the prediction's RK4 "
                          f"step must be at most {ranges.NMPC_STEP:g} s (the UAV's attitude moves within tenths of "
                          "a second); raise N or substeps")
    params = d.get("parameters", {})
    try:
        settings = presets.resolve(preset, d.get("plant"), d.get("controller"), d.get("sensors"))
    except presets.PresetError as err:
        raise ConfigError(f"{source}: {err}") from None
    # the schedule's distances follow the tether of the plant that runs: parameters, then the plant table
    plant = {**SYSTEMS[system], **params, **settings["plant"]}
    schedule = ScheduleC1Params(**{**_length_defaults(plant), **d.get("schedule", {})})
    _check_reach(schedule, plant.get("l", TABLE1["l"]), source)
    if d.get("path"):
        _check_path(d["path"], source)
    line = tether.resolve(d.get("tether", {}), source)
    if line["model"] == "lumped" and (control != "dsvcs" or d.get("path")):
        raise ConfigError(f"{source}: tether.model = 'lumped' runs in the compiled closed loop of the DSVCS only "
                          "(not with control = 'nmpc' or a [path])")
    if line["model"] == "lumped" and hydro == "bem":
        raise ConfigError(f"{source}: tether.model = 'lumped' takes hydro = 'table1' (its generated body step has "
                          "no radiation memory)")
    return ScenarioConfig(d["name"], d.get("description", ""), d["duration"], system, coupling,
                          d.get("seed", 0), d.get("noise", True), env, params, schedule, source, d,
                          immersion, d.get("strict", presets.PRESETS[preset].strict), preset, settings, control,
                          d.get("nmpc", {}), d.get("path", {}), impact, line, hydro)


def _check_path(table: dict, source: str) -> None:
    """A [path] whose keys belong to its kind and that ``guidance.from_table`` builds."""
    kind = table.get("kind", "waypoints")
    if kind not in PATH_KEYS:
        raise ConfigError(f"{source}: path.kind {kind!r} is unknown (known: {', '.join(PATH_KEYS)})")
    foreign = [k for k in table if any(k in keys for other, keys in PATH_KEYS.items() if other != kind)]
    if foreign:
        raise ConfigError(f"{source}: path.{foreign[0]} does not apply to a {kind} path (it takes "
                          f"{', '.join(PATH_KEYS[kind])}, speed, lookahead and k_i) and would be ignored")
    if kind == "waypoints" and "points" not in table:
        raise ConfigError(f"{source}: path.points: missing (a waypoints path needs at least two points)")
    try:
        guidance.from_table(table, ranges.PLANT_DT)
    except ValueError as err:
        raise ConfigError(f"{source}: {err}") from None


def _check_reach(schedule: ScheduleC1Params, l: float, source: str) -> None:
    """The schedule's distances within the tether's length: the UAV is never farther than l from the buoy
    (r <= l, (30)), so a setpoint beyond it is never reached and the position law pulls against the tether."""
    for key in ("r_hover", "r_approach", "r_pull"):
        r = getattr(schedule, key)
        if r > l:
            raise ConfigError(f"{source}: schedule.{key} = {r:g} m is longer than the tether (l = {l:g} m): the UAV "
                              "is never farther than l from the buoy, so the setpoint would never be reached")


def _length_defaults(params: dict) -> dict:
    """Schedule distances that scale with the tether length l unless a file sets them (Sec. 4.2:
    approach at l - 0.3 m, pull at r = l). The pull altitude z_u_pull, 45 deg above the buoy's
    floating draft, is left to ``scenarios.run.setup``, which knows the draft (None here)."""
    l = params.get("l", TABLE1["l"])
    base = ScheduleC1Params()
    return {"r_approach": l - (TABLE1["l"] - base.r_approach), "r_pull": l, "z_u_pull": None}


def names() -> list[str]:
    """The scenarios shipped with the package, in file order."""
    return sorted(p.stem for p in FILES.glob("*.toml"))


def read(path: str | Path) -> dict:
    """The raw content of a TOML scenario file, with a one-line error if it does not parse."""
    path = Path(path)
    try:
        return tomllib.loads(path.read_text(encoding="utf-8-sig"))      # a BOM is fine
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such scenario file") from None
    except OSError as err:
        raise ConfigError(f"{path}: cannot read the scenario file: {err.strerror or err}") from None
    except UnicodeDecodeError as err:
        raise ConfigError(f"{path}: not UTF-8 text (byte {err.object[err.start]:#04x} at offset {err.start})") from None
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"{path}: malformed TOML: {err}") from None


def load(scenario: str | Path, overrides: list[str] | None = None, extra: dict | None = None,
         extra_source: str = "") -> ScenarioConfig:
    """A shipped scenario by name (C1, C2, E1..E7) or a TOML file by path, with the tables of ``extra``
    (a ``--config`` file, named ``extra_source``) merged in and then the overrides. A preset that carries
    values for a shipped scenario (``presets.Preset.scenarios``) puts them under both."""
    if not isinstance(scenario, (str, Path)) or not str(scenario).strip():
        raise ConfigError(f"scenario: expected a name or a path to a .toml file, got {scenario!r}")
    text = str(scenario)
    if Path(text).is_dir():
        raise ConfigError(f"{text}: is a folder, not a scenario file")
    if text.endswith(".toml") or Path(text).is_file():
        path = Path(text)
    elif (FILES / f"{text}.toml").is_file():
        path = FILES / f"{text}.toml"
    else:
        raise ConfigError(f"unknown scenario {text!r}; known: {', '.join(names())} (or a path to a .toml file)")
    raw, shipped = read(path), path.parent == FILES
    compose = lambda base: override(merged(base, extra or {}), overrides or [])          # noqa: E731
    data = compose(raw)
    name = data.get("preset", presets.DEFAULT)
    preset = presets.PRESETS.get(name) if isinstance(name, str) else None
    as_run = preset.scenarios.get(raw.get("name")) if preset is not None and shipped else None
    if as_run:
        data = compose(merged(raw, as_run))
    sc = from_data(data, (path.name if shipped else str(path)) + (f" + {extra_source}" if extra_source else ""))
    _check_ignored(sc, overrides or [], (extra or {}).get("parameters", {}), extra_source or "the --config file")
    if as_run:
        sc.settings["scenario"] = copy.deepcopy(as_run)      # recorded with the settings in the results
    return sc


def _check_ignored(sc: ScenarioConfig, overrides: list[str], extra_parameters: dict, extra_source: str) -> None:
    """Refuse a setting that would be ignored: ``--set parameters.K=...`` or a ``--config`` file's
    ``[parameters] K`` where the plant takes another value of K from its plant table (a preset's or the
    scenario's), ``--set nmpc.*`` while the DSVCS tows."""
    given = [(f"--set {k}", k.removeprefix("parameters.")) for k in (a.partition("=")[0].strip() for a in overrides)
             if k.startswith("parameters.")] + [(f"{extra_source}: parameters.{k}", k) for k in extra_parameters]
    for where, name in given:
        if name in sc.settings["plant"] and sc.settings["plant"][name] != sc.params.get(name):
            raise ConfigError(f"{where}: the plant takes plant.{name} = {sc.settings['plant'][name]:g} (preset "
                              f"{sc.preset!r} or the scenario's [plant]), so parameters.{name} would be ignored; "
                              f"set plant.{name} instead")
    for a in overrides:
        key = a.partition("=")[0].strip()
        if key.startswith("nmpc") and sc.control != "nmpc":
            raise ConfigError(f"--set {key}: the NMPC does not run (control = {sc.control!r}: the DSVCS tows), so it "
                              "would be ignored; add --controller nmpc (control = 'nmpc')")


def merged(data: dict, over: dict) -> dict:
    """``data`` with the tables of ``over`` merged in, key by key (lists and values replaced)."""
    out = copy.deepcopy(data)
    for k, v in over.items():
        out[k] = merged(out.get(k, {}), v) if isinstance(v, dict) and isinstance(out.get(k, {}), dict) else copy.deepcopy(v)
    return out
