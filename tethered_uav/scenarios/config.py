"""Scenarios as TOML files: loading, validation and ``--set`` overrides by dotted name.

A scenario file (see ``scenario_files/*.toml``) has the top-level keys of ``SCHEMA``; every
value is checked for its key and type, and a bad file gives one ``ConfigError`` line that
names the file and the key. Parameters are validated by ``parameters.validate`` when the plant
is built.
"""
from __future__ import annotations

import copy
import dataclasses
import difflib
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..control.nmpc import Settings as NMPCSettings
from ..control.references import ScheduleC1Params
from ..model.environment import Environment, Waves
from ..model.parameters import SYSTEMS, TABLE1

FILES = Path(__file__).parent / "files"


class ConfigError(ValueError):
    """A scenario file or override that is malformed, unknown or of the wrong type."""


_NUMBER = "number"
_SCHEDULE = {f.name: ("filter" if f.name.endswith("_filter") else _NUMBER)
             for f in dataclasses.fields(ScheduleC1Params)}
SCHEMA: dict[str, Any] = {
    "name": str, "description": str, "duration": _NUMBER, "system": str, "coupling": str,
    "seed": int, "noise": bool,
    "environment": {"current_speed": _NUMBER, "current_heading": _NUMBER, "wind": "pair",
                    "waves": "waves"},
    "parameters": {k: _NUMBER for k in TABLE1},
    "schedule": _SCHEDULE,
    "controller": str,
    "nmpc": {f.name: {bool: bool, str: str, int: int}.get(type(f.default), _NUMBER)
             for f in dataclasses.fields(NMPCSettings) if f.name not in ("weights", "torque_max")},
}
SCHEMA["path"] = {"kind": str, "legs": int, "length": _NUMBER, "spacing": _NUMBER, "lead_in": _NUMBER,
                  "start": "pair", "center": "pair", "radius": _NUMBER, "turns": _NUMBER, "points": "points",
                  "speed": _NUMBER, "lookahead": _NUMBER, "k_i": _NUMBER}
CONTROLLERS = ("dsvcs", "nmpc")
_WAVE = {"A": _NUMBER, "T": _NUMBER, "psi": _NUMBER, "sigma": _NUMBER}


@dataclass(frozen=True)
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
    controller: str = "dsvcs"       # "nmpc": the DSVCS couples, control.handover's NMPC tows
    nmpc: dict = dataclasses.field(default_factory=dict)    # control.nmpc.Settings overrides
    path: dict = dataclasses.field(default_factory=dict)    # a world-frame buoy path (control.guidance)


def _suggest(key: str, known) -> str:
    close = difflib.get_close_matches(key, list(known), n=1)
    return f" (did you mean {close[0]!r}?)" if close else f" (known: {', '.join(known)})"


def _check(value: Any, kind: Any, where: str) -> Any:
    """Check one value against its schema kind; returns it normalised (numbers as float)."""
    if isinstance(kind, dict):
        if not isinstance(value, dict):
            raise ConfigError(f"{where}: expected a table, got {type(value).__name__}")
        out = {}
        for k, v in value.items():
            if k not in kind:
                raise ConfigError(f"{where}.{k}: unknown key{_suggest(k, kind)}".lstrip("."))
            out[k] = _check(v, kind[k], f"{where}.{k}".lstrip("."))
        return out
    if kind is _NUMBER:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ConfigError(f"{where}: expected a finite number, got {value!r}")
        return float(value)
    if kind in (str, int, bool):
        if type(value) is not kind:
            raise ConfigError(f"{where}: expected {kind.__name__}, got {value!r}")
        return value
    if kind == "pair":
        if not (isinstance(value, list) and len(value) == 2):
            raise ConfigError(f"{where}: expected two numbers [x, y], got {value!r}")
        return [_check(v, _NUMBER, where) for v in value]
    if kind == "points":
        if not (isinstance(value, list) and len(value) >= 2):
            raise ConfigError(f"{where}: expected at least two [x, y] points, got {value!r}")
        return [_check(v, "pair", f"{where}[{i}]") for i, v in enumerate(value)]
    if kind == "filter":
        if not (isinstance(value, list) and len(value) in (2, 3) and type(value[0]) is int):
            raise ConfigError(f"{where}: expected [order, omega_n] or [order, omega_n, zeta], got {value!r}")
        omega, *zeta = (_check(v, _NUMBER, where) for v in value[1:])
        return (value[0], omega, zeta[0] if zeta else None)        # None: critically damped
    if kind == "waves":
        if not isinstance(value, list):
            raise ConfigError(f"{where}: expected an array of wave tables, got {value!r}")
        waves = [_check(w, _WAVE, f"{where}[{i}]") for i, w in enumerate(value)]
        for i, w in enumerate(waves):
            missing = set(_WAVE) - set(w)
            if missing:
                raise ConfigError(f"{where}[{i}]: missing {', '.join(sorted(missing))}")
        return waves
    raise AssertionError(kind)


def _parse_value(text: str, where: str) -> Any:
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text                     # a bare word is a string (e.g. --set system=S1)


def override(data: dict, assignments: list[str]) -> dict:
    """Apply ``key.sub=value`` assignments (TOML values) to a copy of the scenario data."""
    out = copy.deepcopy(data)
    for a in assignments:
        key, sep, text = a.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ConfigError(f"--set {a!r}: expected key=value, e.g. parameters.l=10")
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
        d = _check(data, SCHEMA, "")
    except ConfigError as err:
        raise ConfigError(f"{source}: {err}") from None
    for key in ("name", "duration"):
        if key not in d:
            raise ConfigError(f"{source}: missing key {key!r}")
    if d["duration"] <= 0:
        raise ConfigError(f"{source}: duration must be positive, got {d['duration']}")
    system = d.get("system", "table1")
    if system not in SYSTEMS:
        raise ConfigError(f"{source}: system {system!r} is unknown (known: {', '.join(SYSTEMS)})")
    coupling = d.get("coupling", "paper")
    if coupling not in ("paper", "full"):
        raise ConfigError(f"{source}: coupling {coupling!r} is unknown (known: paper, full)")
    e = d.get("environment", {})
    waves = e.get("waves", [])
    env = Environment(Waves(tuple(w["A"] for w in waves), tuple(w["T"] for w in waves),
                            tuple(w["psi"] for w in waves), tuple(w["sigma"] for w in waves)),
                      U_1=e.get("current_speed", 0.0), psi_1=e.get("current_heading", 0.0),
                      wind=tuple(e.get("wind", (0.0, 0.0))))
    controller = d.get("controller", "dsvcs")
    if controller not in CONTROLLERS:
        raise ConfigError(f"{source}: controller {controller!r} is unknown (known: {', '.join(CONTROLLERS)})")
    params = d.get("parameters", {})
    schedule = ScheduleC1Params(**{**_length_defaults({**SYSTEMS[system], **params}), **d.get("schedule", {})})
    return ScenarioConfig(d["name"], d.get("description", ""), d["duration"], system, coupling,
                          d.get("seed", 0), d.get("noise", True), env, params, schedule, source, d, controller,
                          d.get("nmpc", {}), d.get("path", {}))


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
        return tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such scenario file") from None
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"{path}: malformed TOML: {err}") from None


def load(scenario: str | Path, overrides: list[str] | None = None) -> ScenarioConfig:
    """A shipped scenario by name (C1, C2, E1..E7) or a TOML file by path, with overrides."""
    text = str(scenario)
    if text.endswith(".toml") or Path(text).is_file():
        path = Path(text)
    elif (FILES / f"{text}.toml").is_file():
        path = FILES / f"{text}.toml"
    else:
        raise ConfigError(f"unknown scenario {text!r}; known: {', '.join(names())} (or a path to a .toml file)")
    data = override(read(path), overrides or [])
    return from_data(data, path.name if path.parent == FILES else str(path))
