"""Physical parameters: Table 1 of the paper as the default, by the names of the model.

Values the paper leaves open are marked; MODEL.md gives the reason for each.
"""
from __future__ import annotations

import difflib
import numbers

import numpy as np

from ..errors import TetheredUAVError

TABLE1: dict[str, float] = {
    "m_u": 5.0, "J_u_xx": 0.16, "J_u_yy": 0.16, "J_u_zz": 0.22,
    "m_b": 12.5, "J_b_xx": 0.07, "J_b_yy": 0.21, "J_b_zz": 0.21,
    "a11": 0.625, "a22": 19.6, "a33": 12.5, "a44": 0.065, "a55": 0.068, "a66": 0.105,
    "b11": 0.0, "b22": 0.0, "b33": 27.5, "b44": 0.0, "b55": 0.0, "b66": 0.0,
    "l": 7.0, "g": 9.81, "rho_w": 1000.0, "rho_a": 1.22,
    "nu_w": 1.787e-6,                       # not in Table 1: kinematic viscosity of water
    "l_b": 0.8, "h_b": 0.25,
    "x_GH_b": 0.4, "y_GH_b": 0.0, "z_GH_b": 0.0,
    "x_GH_u": 0.0, "y_GH_u": 0.0, "z_GH_u": 0.0,
    "x_GB": 0.0, "y_GB": 0.0, "z_GB": 0.0,  # not in Table 1: centre of buoyancy below CG
    "C_u1": 0.2, "C_u2": 0.2, "C_u3": 0.2, "A_u1": 0.08, "A_u2": 0.08, "A_u3": 0.1,
    "D_u4": 0.0, "D_u5": 0.0, "D_u6": 0.0,  # not in Table 1: UAV rotational damping
    "Re_min": 1.0e5,                        # not in Table 1: floor of the ITTC-1957 line
    "wet": 1.0,                             # not physical: the hull's wetting W (1 wet, 0 airborne); the plant sets it
    # not in Table 1: switches of the authors' plant variant, 0 off / 1 on (MODEL.md)
    "yaw_pitch_coupling": 0.0, "skin_friction_per_axis": 0.0, "skin_friction_rotational": 1.0,
    "wetted_end_faces": 1.0, "skin_friction_world_re": 0.0, "attitude_authors": 0.0, "yaw_only_rotation": 0.0,
    "stokes_drift_authors": 0.0,
    # not in the paper: the lumped-mass line's ends at the bodies' centres of gravity (1), where the rigid
    # tether's kinematics (C9) put it, or at the hinges (0, the default); its force acts at the hinges either way
    "tether_at_centres": 0.0,
    # not in the paper: the tether's switching thresholds of the hybrid plant (sim/hybrid.py; MODEL.md)
    "taut_margin": 0.0,                     # m: slack -> taut once r >= l + taut_margin
    "slack_tension": 0.0,                   # N: taut -> slack once the tension T < slack_tension
}
SWITCHES = ("yaw_pitch_coupling", "skin_friction_per_axis", "skin_friction_rotational", "wetted_end_faces",
            "skin_friction_world_re", "attitude_authors", "yaw_only_rotation", "stokes_drift_authors",
            "tether_at_centres")

SYSTEMS: dict[str, dict[str, float]] = {
    "table1": {},                          # Section 4: Table 1 as printed
    "S1": {"l": 10.0, "m_b": 16.0},        # Section 4.4 (a): longer cable, heavier buoy
    "S2": {"l": 15.0, "m_b": 16.0},        # Section 4.4 (a): as S1 with l = 15 m
}

_POSITIVE = ("m_u", "m_b", "J_u_xx", "J_u_yy", "J_u_zz", "J_b_xx", "J_b_yy", "J_b_zz",
             "l", "l_b", "h_b", "g", "rho_w", "rho_a", "nu_w", "Re_min")
_NON_NEGATIVE = (tuple(f"a{i}{i}" for i in range(1, 7)) + tuple(f"b{i}{i}" for i in range(1, 7))
                 + ("C_u1", "C_u2", "C_u3", "A_u1", "A_u2", "A_u3", "D_u4", "D_u5", "D_u6", "taut_margin"))


class ParameterError(TetheredUAVError):
    """A parameter set that is unknown, mistyped or physically meaningless."""


def _violation(name: str, value: float, rule: str, why: str = "") -> ParameterError:
    return ParameterError(f"parameter {name} = {value:.6g} violates {rule}" + (f" ({why})" if why else ""))


def _suggest(name: str, known: list[str]) -> str:
    lower = {k.lower(): k for k in known}
    close = difflib.get_close_matches(name.lower(), list(lower), n=1)
    return f" (did you mean {lower[close[0]]!r}?)" if close else ""


def _number(name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ParameterError(f"parameter {name} = {value!r} has type {type(value).__name__}; "
                             "expected a real number (int or float)")
    return float(value)


def parameters(system: str = "table1", overrides: dict[str, float] | None = None) -> dict[str, float]:
    """Table 1, then the overrides of ``system`` (see ``SYSTEMS``), then ``overrides``; validated."""
    if system not in SYSTEMS:
        raise ParameterError(f"unknown system {system!r}{_suggest(str(system), list(SYSTEMS))}; "
                             f"known systems: {', '.join(map(repr, SYSTEMS))}")
    p = {**TABLE1, **SYSTEMS[system], **(overrides or {})}
    validate(p)
    return {k: float(v) for k, v in p.items()}


def validate(p: dict[str, float]) -> None:
    """Raise ParameterError unless ``p`` is a complete, physically meaningful parameter set."""
    for name in p:
        if name not in TABLE1:
            raise ParameterError(f"unknown parameter {name!r}{_suggest(str(name), list(TABLE1))}")
    missing = [k for k in TABLE1 if k not in p]
    if missing:
        raise ParameterError(f"missing parameter(s): {', '.join(missing)}")
    v = {k: _number(k, x) for k, x in p.items()}
    for k, x in v.items():
        if not np.isfinite(x):
            raise _violation(k, x, f"{k} is finite")
    for k in _POSITIVE:
        if not v[k] > 0:
            raise _violation(k, v[k], f"{k} > 0", "must be strictly positive")
    for k in _NON_NEGATIVE:
        if not v[k] >= 0:
            raise _violation(k, v[k], f"{k} >= 0", "must be non-negative")
    for k in SWITCHES:
        if v[k] not in (0.0, 1.0):
            raise _violation(k, v[k], f"{k} in {{0, 1}}", "a switch of the plant: 0 off, 1 on")
    displaced = v["rho_w"] * v["l_b"] * v["h_b"] * v["h_b"]
    if not v["m_b"] < displaced:
        raise _violation("m_b", v["m_b"], f"m_b < rho_w * l_b * h_b * h_b = {displaced:.6g}",
                         "a buoy heavier than the water it displaces sinks")
    hinges = sum(float(np.linalg.norm([v[f"{c}_GH_{s}"] for c in "xyz"])) for s in "bu")
    if not v["l"] > hinges:
        raise _violation("l", v["l"], f"l > |r_GH,b| + |r_GH,u| = {hinges:.6g}",
                         "the tether must be longer than the hinge offsets it spans")
    if not v["slack_tension"] <= 0:
        raise _violation("slack_tension", v["slack_tension"], "slack_tension <= 0",
                         "a taut tether holds while it pulls; the threshold is a tolerance below zero")
    if v["wet"] not in (0.0, 1.0):
        raise _violation("wet", v["wet"], "wet = 0 or 1", "the hull is either wet or airborne")
    if not v["Re_min"] > 100:
        raise _violation("Re_min", v["Re_min"], "Re_min > 100",
                         "the ITTC line 0.075/(log10 Re - 2)^2 is singular at Re = 100")
