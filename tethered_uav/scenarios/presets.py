"""Presets: one word for a coherent bundle of plant variant, controller settings and sensor model.

* ``tuned`` (the default): today's controller (``laws.TUNED`` and the DSVCS mechanisms of MODEL.md)
  on the physical Table-1 plant;
* ``authors``: the authors' model as coded (../shared/reference/authors-code.md): their plant
  artefacts, gains, clamps, rate and tension estimate, and the sensor errors of their run;
* ``paper``: Section 4.1 as printed, with no mechanism the paper does not name.

Each preset sets values of three tables, ``plant`` (parameters and plant switches, MODEL.md),
``controller`` (``DSVCS`` options) and ``sensors``; a scenario file's tables of the same names and
``--set plant.KEY=...``, ``--set controller.KEY=...``, ``--set sensors.KEY=...`` override them one by
one. ``resolve`` gives every value in force (written to the run's JSON).
"""
from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from ..control.dsvcs import (
    ATTITUDE_FF,
    BUOY_ACCELERATIONS,
    COUPLING_FLAGS,
    DSVCS,
    HEAVE_FILTERS,
    MODE_BLENDS,
    REFERENCE_RATES,
    TENSION_ESTIMATES,
    UB_FILTER_STARTS,
    YAW_REFERENCES,
)
from ..control.laws import CP_TERMS, GAINS
from ..control.sensors import MODELS, SIGNALS, SensorSpec
from ..model.parameters import TABLE1

DEFAULT = "tuned"

# DSVCS options a preset or an override may set, with today's values (the tuned preset)
_OPTIONS = ("blend_time", "couple_margin", "decouple_margin", "windup_band", "tau_T", "tau_a", "tau_heave",
            "tilt_ff", "tau_yaw", "tau_psi", "heading_filter", "tension_estimate", "radial_raw_accel",
            "gain_schedule", "clamps", "T_min", "heave_filter", "tau_z", "mode_blend", "reference_rates",
            "attitude_ff", "cp_terms", "ub_filter_start", "coupling_flags", "yaw_reference", "buoy_acceleration",
            "radial_hold")
_FIELDS = {f.name: f.default for f in dataclasses.fields(DSVCS)}
CONTROLLER: dict[str, Any] = {"rate_hz": 1.0 / _FIELDS["dt"], "gains": "tuned", "du_max": GAINS["tuned"].du_max,
                              "integrator_bounds": "none", **{k: _FIELDS[k] for k in _OPTIONS}}
INTEGRATOR_BOUNDS = {"none": None, "authors": (10.0, 2.0, 2.0, *np.radians([15.0, 15.0, 45.0]))}
SENSORS: dict[str, Any] = {"model": "paper", "bias_fraction": 0.5, "rate_noise": 0.0, "replay": "", "replay_gps": ""}
CHOICES = {"gains": tuple(GAINS), "tension_estimate": TENSION_ESTIMATES, "heave_filter": HEAVE_FILTERS,
           "integrator_bounds": tuple(INTEGRATOR_BOUNDS), "model": MODELS, "mode_blend": MODE_BLENDS,
           "reference_rates": REFERENCE_RATES, "attitude_ff": ATTITUDE_FF, "cp_terms": CP_TERMS,
           "ub_filter_start": UB_FILTER_STARTS, "coupling_flags": COUPLING_FLAGS, "yaw_reference": YAW_REFERENCES,
           "buoy_acceleration": BUOY_ACCELERATIONS}


@dataclasses.dataclass(frozen=True)
class Preset:
    description: str
    plant: dict = dataclasses.field(default_factory=dict)
    controller: dict = dataclasses.field(default_factory=dict)
    sensors: dict = dataclasses.field(default_factory=dict)
    immersion: str = "wetted"       # sim.hybrid.IMMERSIONS, unless the scenario sets ``immersion``
    strict: bool = False            # stop when the buoy leaves the water (32), unless the scenario sets ``strict``
    impact: str = "plastic"         # sim.hybrid.IMPACTS, unless the scenario sets ``impact``
    # per shipped scenario, scenario-file values (tables ``environment``, ``plant``, ...) that replace the
    # file's own under this preset, as the preset's authors ran that scenario; ``--set`` still overrides them
    scenarios: dict = dataclasses.field(default_factory=dict)


# the authors' plant artefacts (MODEL.md, "The authors' plant variant"): their yaw row with its
# implicit-expansion inertia, added masses a22 = a44 = a55 = 0.625 and a66 = 12.5 (C1's fit), yaw damping
# 1.0 N m s, skin friction per body axis with Re floored at 0.5e5, no rotational skin friction, no end faces in
# the wetted area; heave radiation damping b33 as their init computes it, b_33 = 2 m_b mean(omega_h) with
# omega_h = wave.omega of wave.T = [8; 5] s (whatever the amplitudes; C1 has none) and m_b = rho_w Vol / 4
# = 12.5 kg: 25.5 N s/m (Table 1: 27.5, i.e. one wave of 5.7 s)
AUTHORS_WAVE_PERIODS = (8.0, 5.0)                  # s, wave.T of src/init_ML_UAV_3D_2.m


def authors_b33(periods: tuple[float, ...], m_b: float = 12.5) -> float:
    """Their init's heave radiation damping, b_33 = 2 m_b mean(2 pi / wave.T) over its period vector."""
    return 2 * m_b * float(np.mean([2 * np.pi / T for T in periods]))


AUTHORS_B33 = authors_b33(AUTHORS_WAVE_PERIODS)
# C2 as they ran it (authors-code.md, "Scenarios as the authors ran them"): one wave of 0.6 m, 5.0 s, sigma = 0
# along psi_w = 0 (a fit of their logged zeta leaves 1e-11 m), not the paper's 0.75 m, 5.7 s, sigma = pi; their
# init's period vector then (5, 4) s, so b_33 = 35.3 N s/m (their C2 heave balance closes with it)
AUTHORS_C2_PERIODS = (5.0, 4.0)
AUTHORS_SCENARIOS = {"C2": {"environment": {"waves": [{"A": 0.6, "T": 5.0, "psi": 0.0, "sigma": 0.0}]},
                            "plant": {"b33": authors_b33(AUTHORS_C2_PERIODS)}}}
AUTHORS_PLANT = {"yaw_pitch_coupling": 1.0, "a22": 0.625, "a44": 0.625, "a55": 0.625, "a66": 12.5, "b66": 1.0,
                 "b33": AUTHORS_B33,
                 # their Simulink model (authors-code.md, "Read from the Simulink file itself"): skin friction from
                 # world-axis Reynolds numbers (replacing the body-axis stand-in skin_friction_per_axis), roll and
                 # pitch the saturated world-frame slopes, the yaw-only yaw row, the Stokes drift at a fixed depth,
                 # coupled once r >= l + 3 mm, decoupled once T <= -0.01 N
                 "skin_friction_world_re": 1.0, "attitude_authors": 1.0, "yaw_only_rotation": 1.0,
                 "stokes_drift_authors": 1.0, "taut_margin": 0.003, "slack_tension": -0.01,
                 "skin_friction_rotational": 0.0, "wetted_end_faces": 0.0,
                 "Re_min": 0.5e5,
                 # their UAV drag C_d A = 0.2 x 0.0331 m^2 (authors-code.md, "Wind"), taken for every axis
                 "A_u1": 0.0331, "A_u2": 0.0331, "A_u3": 0.0331}
# the mechanisms of the tuned controller that neither the paper nor the authors' code has, at their off values
_NO_MECHANISMS = {"heading_filter": False, "windup_band": float("inf"), "du_max": float("inf"),
                  "tilt_ff": 1.0, "tau_a": 0.0, "tau_heave": 0.0, "radial_raw_accel": False}

PRESETS: dict[str, Preset] = {
    "tuned": Preset("today's controller (laws.TUNED and its mechanisms) on the Table-1 plant"),
    "authors": Preset("the authors' model as coded: their plant artefacts, 500 Hz controller, gains, clamps, "
                      "tension estimate and the sensor errors of their run",
                      plant=AUTHORS_PLANT,
                      controller={**_NO_MECHANISMS, "rate_hz": 500.0, "gains": "authors", "gain_schedule": True,
                                  "clamps": True, "integrator_bounds": "authors", "tension_estimate": "authors",
                                  "heave_filter": "authors", "mode_blend": "authors", "reference_rates": "authors",
                                  "attitude_ff": "authors", "cp_terms": "authors_buoy", "ub_filter_start": "authors",
                                  "coupling_flags": "authors", "yaw_reference": "measured",
                                  "buoy_acceleration": "authors", "radial_hold": True},
                      sensors={"model": "authors_chain", "bias_fraction": 0.0},
                      immersion="authors", impact="authors", scenarios=AUTHORS_SCENARIOS),
    "paper": Preset("Section 4.1 as printed: its gains and sensor figures, (66) as printed, no other mechanism",
                    controller={**_NO_MECHANISMS, "gains": "paper", "tension_estimate": "surge"},
                    strict=True),      # the paper's model holds only with the buoy in the water, (32)
}


class PresetError(ValueError):
    """An unknown preset, option or option value."""


def _check(table: str, key: str, value: Any, default: Any) -> Any:
    where = f"{table}.{key}"
    if key in CHOICES:
        if value not in CHOICES[key]:
            raise PresetError(f"{where} = {value!r} is unknown (known: {', '.join(map(str, CHOICES[key]))})")
        return value
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise PresetError(f"{where}: expected true or false, got {value!r}")
        return value
    if isinstance(default, str):
        if not isinstance(value, str):
            raise PresetError(f"{where}: expected a string, got {value!r}")
        return value
    if isinstance(value, bool) or not isinstance(value, (int, float)) or np.isnan(value):
        raise PresetError(f"{where}: expected a number, got {value!r}")
    return float(value)


def resolve(name: str, plant: dict | None = None, controller: dict | None = None,
            sensors: dict | None = None) -> dict[str, dict]:
    """Every value the preset ``name`` sets, with the overrides of the three tables applied and checked."""
    if name not in PRESETS:
        raise PresetError(f"unknown preset {name!r} (known: {', '.join(PRESETS)})")
    pr = PRESETS[name]
    out = {"plant": {**pr.plant}, "controller": {**CONTROLLER, **pr.controller}, "sensors": {**SENSORS, **pr.sensors}}
    for table, over, defaults in (("controller", controller, CONTROLLER), ("sensors", sensors, SENSORS)):
        for k, v in (over or {}).items():
            if k not in defaults:
                raise PresetError(f"{table}.{k}: unknown key (known: {', '.join(defaults)})")
            out[table][k] = _check(table, k, v, defaults[k])
    for k, v in (plant or {}).items():
        if k not in TABLE1:
            raise PresetError(f"plant.{k}: unknown parameter or switch")
        out["plant"][k] = _check("plant", k, v, TABLE1[k])
    if not out["controller"]["rate_hz"] > 0:
        raise PresetError(f"controller.rate_hz = {out['controller']['rate_hz']!r} must be positive")
    if out["sensors"]["replay_gps"] and not out["sensors"]["replay"]:
        raise PresetError(f"sensors.replay_gps = {out['sensors']['replay_gps']!r} needs sensors.replay (the GPS errors "
                          "are recovered from the replay file's e_x_b, e_y_b, e_z_b)")
    if out["sensors"]["replay"] and out["sensors"]["model"] != "authors_chain":
        raise PresetError(f"sensors.replay = {out['sensors']['replay']!r} needs sensors.model = 'authors_chain' "
                          f"(got {out['sensors']['model']!r})")
    return out


def controller_options(settings: dict) -> dict[str, Any]:
    """The DSVCS keyword arguments of resolved settings (``resolve``)."""
    c = dict(settings["controller"])
    gains = dataclasses.replace(GAINS[c.pop("gains")], du_max=c.pop("du_max"))
    bounds = INTEGRATOR_BOUNDS[c.pop("integrator_bounds")]
    return {"dt": 1.0 / c.pop("rate_hz"), "gains": gains, "integrator_bounds": bounds, **c}


def sensor_spec(settings: dict, enabled: bool, rate_hz: float) -> SensorSpec:
    """The sensor model of resolved settings."""
    s = settings["sensors"]
    bias = tuple(0.0 if n == "psi_b" else s["bias_fraction"] for n in SIGNALS)      # no psi_b bias (MODEL.md)
    return SensorSpec(bias_fraction=bias, sample_rate_hz=rate_hz, enabled=enabled, model=s["model"],
                      rate_noise=s["rate_noise"], replay=s["replay"], replay_gps=s["replay_gps"])
