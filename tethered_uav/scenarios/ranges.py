"""The range of every number a scenario, ``--set`` or the API may set, with its reason, in one table.

``RANGES`` maps ``table.key`` (``controller.rate_hz``, ``nmpc.N``, ``path.turns``, ``parameters.l``, ...)
to a ``Number``: its bounds (upper bounds included: each keeps a run's memory, time and numbers
sane), whether it is an integer, and why. ``config.SCHEMA`` takes its kinds from here, so every key
is checked in ``config.check`` and nowhere else; ``markdown()`` is the table of MODEL.md ("Ranges
of the settings"). Infinity passes only where it means "off" (``off`` says what is off).
"""
from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from typing import Any

from ..errors import ConfigError
from ..model.parameters import SWITCHES, TABLE1

PLANT_DT = 0.002           # s, the plant's step (500 Hz): a controller's period is a whole number of them
MAX_DURATION = 1.0e4       # s; a run keeps about 4 kB per 20 ms control step (10^4 s: about 2 GB)


@dataclass(frozen=True)
class Number:
    """A finite real number (an integer if ``integer``) in [lo, hi], lo excluded if ``above``, hi if
    ``below``; +inf too if ``off`` says what inf turns off. NaN never passes. ``why``: the reason."""
    lo: float = -math.inf
    hi: float = math.inf
    above: bool = False
    below: bool = False
    integer: bool = False
    unit: str = ""
    why: str = ""
    off: str = ""
    step: float = 0.0          # > 0: a rate whose period 1 / value is a whole number of steps of this length

    @property
    def infinite(self) -> bool:
        return bool(self.off)

    def describe(self) -> str:
        what = "an integer" if self.integer else ("a number" if self.off else "a finite number") + (
            f" of {self.unit}" if self.unit else "")
        lo, hi = (f"{int(b)}" if self.integer and math.isfinite(b) else f"{b:g}" for b in (self.lo, self.hi))
        if self.lo > -math.inf and self.hi < math.inf:
            text = f"{what} in {'(' if self.above else '['}{lo}, {hi}{')' if self.below else ']'}"
        elif self.lo > -math.inf:
            text = f"{what} {'>' if self.above else '>='} {lo}"
        elif self.hi < math.inf:
            text = f"{what} {'<' if self.below else '<='} {hi}"
        else:
            text = what
        return text + (f", or inf ({self.off})" if self.off else "")

    def fail(self, value: Any, where: str) -> ConfigError:
        return ConfigError(f"{where}: expected {self.describe()}, got {value!r}" + (f" ({self.why})" if self.why else ""))

    def check(self, value: Any, where: str) -> float | int:
        ok_type = isinstance(value, numbers.Integral if self.integer else numbers.Real) and not isinstance(value, bool)
        if not ok_type or (not isinstance(value, numbers.Integral) and math.isnan(value)):
            raise self.fail(value, where)
        if self.off and value == math.inf:
            return math.inf
        if not (isinstance(value, numbers.Integral) or math.isfinite(value)):
            raise self.fail(value, where)
        if not (value > self.lo if self.above else value >= self.lo) or not (value < self.hi if self.below
                                                                             else value <= self.hi):
            raise self.fail(value, where)
        if self.step and abs(1 / (value * self.step) - round(1 / (value * self.step))) > 1e-6:
            raise self.fail(value, where)
        return int(value) if self.integer else float(value)


def _lag(what: str) -> Number:
    return Number(0.0, 100.0, unit="s", why=f"{what}; 0 is no lag, and a lag beyond 100 s never settles within a "
                                            "run's phases")


_TIME = Number(0.0, MAX_DURATION, unit="s", why="a time within the longest run (MAX_DURATION)")
_ANGLE = Number(-1000.0, 1000.0, unit="rad", why="an angle of at most 160 turns either way")
_WEIGHT = Number(0.0, 1e6, why="a weight of the NMPC's cost; beyond 1e6 its QP is ill-conditioned")
_COORD = Number(-1e6, 1e6, unit="m", why="a point within 1000 km of the origin (the positions keep mm)")
_DIST = Number(0.0, 100.0, above=True, unit="m", why="a tether distance: at most the longest tether, parameters.l")
_ALT = Number(0.0, 200.0, above=True, unit="m", why="an altitude above the sea, within reach of the longest tether")

CONTROLLER = {
    "rate_hz": Number(10.0, 500.0, unit="Hz", step=PLANT_DT,
                      why="the plant steps at 500 Hz and a control period is a whole number of its steps (10, 20, 25, 50, "
                          "100, 125, 250 or 500 Hz, ...); below 10 Hz the UAV's attitude, with time constants of "
                          "tenths of a second, is not controlled"),
    "du_max": Number(0.0, 100.0, above=True, unit="m/s^2", off="no rate limit",
                     why="the bound of the commanded surge acceleration: positive (0 never moves the buoy); "
                         "beyond 100 m/s^2 it never acts: use inf"),
    "blend_time": Number(PLANT_DT, 100.0, unit="s", why="the blend between the two laws takes at least one plant "
                                                        "step and at most 100 s"),
    "couple_margin": Number(0.0, 1.0, unit="m", why="r within this of l counts as taut; a metre is a slack tether"),
    "decouple_margin": Number(0.0, 1.0, unit="m", why="r shorter than l by this counts as slack"),
    "windup_band": Number(0.0, 100.0, unit="m/s", off="the u_b error always integrated",
                          why="the u_b error is integrated only inside this band; beyond 100 m/s it always is: "
                              "use inf"),
    "tau_T": _lag("the tension estimate's low-pass"), "tau_a": _lag("the buoy acceleration's low-pass"),
    "tau_heave": _lag("the heave rate's low-pass"), "tau_yaw": _lag("the buoy heading's lag behind the azimuth"),
    "tau_psi": _lag("the averaging of the measured heading"),
    "tau_z": Number(PLANT_DT, 100.0, unit="s", why="the authors' heave filter divides by it: at least one plant "
                                                   "step, at most 100 s"),
    "tilt_ff": Number(0.0, 1.0, why="a weight of the tilt-rate feedforward: 0 off, 1 full"),
    "T_min": Number(0.0, 100.0, unit="N", why="the floor of the authors' tension estimate, under the thrust limit "
                                              "u1_max = 108 N"),
}
SENSORS = {
    "bias_fraction": Number(0.0, 1.0, below=True, why="the bias as a share of the mean absolute error: the noise "
                                                      "takes the rest"),
    "rate_noise": Number(0.0, 1.0, why="the share of its signal error's derivative a rate gets: 0 none, 1 all"),
}
NMPC = {
    "horizon": Number(0.0, 20.0, above=True, unit="s", why="the prediction horizon; beyond 20 s the linearisation "
                                                           "of the RTI does not hold"),
    "N": Number(2, 100, integer=True, why="shooting intervals: the QP grows with N (100 intervals: thousands of "
                                          "variables per period)"),
    "substeps": Number(1, 20, integer=True, why="RK4 steps per interval: each is a copy of the model in the QP"),
    "T_min": Number(0.0, 100.0, unit="N", why="(30)'s floor of the tension, under the thrust limit"),
    "hang_margin": Number(0.0, 1.0, below=True, why="the share of T_hang kept free, (31)"),
    "immersion_min": Number(0.0, 1.0, why="a share of the floating volume, (32)"),
    "tilt_max": Number(0.0, math.pi / 2, above=True, below=True, unit="rad", why="a tilt bound below 90 deg"),
    "tilt_margin": Number(0.0, math.pi / 2, below=True, unit="rad", why="kept free under tilt_max (and below it)"),
    "handover_iterations": Number(1, 100, integer=True, why="Gauss-Newton iterations at a hand-over"),
    "iterations": Number(1, 20, integer=True, why="QPs per control period: each takes a period's time budget"),
    "warmup": Number(0.0, 100.0, unit="s", why="the RTI's shadow before the hand-over"),
    "cross_track_scale": Number(0.0, 1e4, unit="m", why="0 off; at most the longest path's extent"),
    "cross_track_tau": _lag("the cross-track error's rate term"),
    "immersion_slack": _WEIGHT,
    "z_u_offset": Number(-100.0, 100.0, unit="m", why="an altitude offset within the longest tether"),
    "z_u_offset_ramp": _lag("the ramp of the altitude offset"),
    "levenberg": Number(0.0, 1e6, why="added to the QP Hessian's diagonal; beyond 1e6 the steps vanish"),
}
NMPC_STEP = 0.25             # s, the largest RK4 step of the NMPC's prediction, horizon / (N * substeps)
NMPC_WEIGHT = _WEIGHT         # every nmpc.weights.* key
PATH = {
    "legs": Number(1, 100, integer=True, why="survey legs of a lawn-mower path (each 24 points of turn)"),
    "length": Number(0.0, 1e4, above=True, unit="m", why="a leg of at most 10 km"),
    "spacing": Number(0.0, 1e3, above=True, unit="m", why="between legs, at most 1 km"),
    "lead_in": Number(0.0, 1e4, unit="m", why="a straight lead-in of at most 10 km"),
    "radius": Number(0.0, 1e4, above=True, unit="m", why="a circle of at most 10 km radius"),
    "turns": Number(0.0, 100.0, above=True, why="turns of a circle path: 120 points each, at most 100 turns"),
    "speed": Number(0.0, 10.0, above=True, unit="m/s", why="the buoy's speed along the path, as schedule.u_b_setpoint"),
    "lookahead": Number(0.0, 1e3, above=True, unit="m", why="the line-of-sight look-ahead"),
    "k_i": Number(0.0, 10.0, why="the integral gain of the cross-track error: 0 off"),
    "coordinate": _COORD,
}
MAX_POINTS = 10_000           # waypoints of a [path] (the guidance scans them every period)
SCHEDULE = {
    "r_hover": _DIST, "r_approach": _DIST, "r_pull": _DIST, "z_u_hover": _ALT, "z_u_pull": _ALT,
    "t_reposition": _TIME, "t_velocity": _TIME, "t_couple": _TIME, "t_azimuth": _TIME,
    "u_b_setpoint": Number(0.0, 10.0, unit="m/s", why="beyond 10 m/s the buoy's drag exceeds what the thrust limit "
                                                      "u1_max = 108 N can pull"),
    "varphi_final": _ANGLE,
    "varphi_rate": Number(0.0, 10.0, unit="rad/s", why="0: a step; faster ramps are steps through the azimuth "
                                                       "filter"),
}
FILTER = {
    "omega_n": Number(0.0, 1000.0, above=True, unit="rad/s", why="the filters step at 500 Hz: omega_n below its "
                                                                 "Nyquist rate pi / 0.002 s = 1571 rad/s"),
    "zeta": Number(0.0, 100.0, above=True, why="a damping ratio"),
}
ENVIRONMENT = {
    "current_speed": Number(0.0, 10.0, unit="m/s", why="a sea current (the strongest tidal races reach 8 m/s)"),
    "current_heading": _ANGLE,
    "wind": Number(-60.0, 60.0, unit="m/s", why="a wind component, at most a hurricane's 60 m/s"),
}
WAVES = {
    "A": Number(0.0, 10.0, unit="m", why="a wave amplitude; the buoy of 0.25 m height is swamped long before"),
    "T": Number(0.5, 100.0, unit="s", why="a wave period; below 0.5 s the wave is shorter than the 0.8 m hull"),
    "psi": _ANGLE, "sigma": _ANGLE,
}
TRIM = {
    "u_b": Number(0.0, 10.0, unit="m/s", why="the buoy's surge, as schedule.u_b_setpoint"),
    "alpha": Number(0.0, 90.0, above=True, below=True, unit="deg",
                    why="the tether's elevation: steady towing needs the UAV above the buoy, below the vertical"),
    "varphi": Number(-360.0, 360.0, unit="deg", why="the tether's azimuth, within a turn either way"),
    "current_speed": ENVIRONMENT["current_speed"], "current_heading": ENVIRONMENT["current_heading"],
}
FIGURES = {
    "clip": Number(0.0, MAX_DURATION, unit="s", why="a time within the longest run"),
    "speedup": Number(0.0, 1000.0, above=True, why="simulated seconds per second of animation"),
    "fps": Number(0.0, 100.0, above=True, why="frames per second of animation"),
}
HYDRO = {
    "panel": Number(1e-3, 0.2, unit="m", why="the largest panel edge of the hull's mesh"),
    "omega-max": Number(0.2, 100.0, unit="rad/s", why="the table's highest frequency (from 0.2 rad/s by 0.2)"),
    "draft": Number(unit="m", why="the hull's draft, checked against the hull: 0 < draft < h_b"),
}
# the [tether] table's numbers (MODEL.md, "Lumped-mass tether"): overrides of the line type's values
TETHER = {
    "N": Number(2, 40, integer=True, why="segments of the lumped line; the coupled step is generated for some "
                                         "sizes only (step_lumped in generated/tether_lumped.json)"),
    "w": Number(0.0, 10.0, above=True, unit="kg/m", why="the line's mass per length: positive (its nodes carry "
                                                         "it), at most a 10 kg/m chain"),
    "d": Number(0.0, 0.1, above=True, unit="m", why="the line's volume-equivalent diameter: positive, at most 10 cm"),
    "EA": Number(0.0, 1e9, above=True, unit="N", why="the axial stiffness: positive (a line without it does not "
                                                      "pull), at most a steel cable's 1e9 N"),
    "BA": Number(0.0, 1e5, unit="N s", why="the internal damping, tension per strain rate: 0 none, at most 1e5 (a "
                                           "critically damped snap of a stiff line, tether.integrator = 'implicit')"),
    "C_dn": Number(0.0, 10.0, why="the normal drag coefficient on d: 0 none, at most 10"),
    "C_dt": Number(0.0, 10.0, why="the tangential drag coefficient on pi d: 0 none, at most 10"),
}
_HINGE = Number(-10.0, 10.0, unit="m", why="a hinge or buoyancy offset within 10 m of the body's centre")
_PARAMETER_HI = {
    "m_u": (100.0, "kg", "a UAV of at most 100 kg"), "m_b": (1e3, "kg", "a buoy of at most a tonne"),
    "l": (100.0, "m", "the straight, massless tether of the model, at most 100 m"),
    "g": (30.0, "m/s^2", "gravity, at most Jupiter's 25 m/s^2"), "rho_w": (2000.0, "kg/m^3", "a liquid's density"),
    "rho_a": (10.0, "kg/m^3", "the air's density"), "nu_w": (1e-3, "m^2/s", "water's kinematic viscosity"),
    "l_b": (10.0, "m", "the hull's length"), "h_b": (5.0, "m", "the hull's height"),
    "Re_min": (1e9, "", "the floor of the ITTC line"), "taut_margin": (1.0, "m", "a switching tolerance of r"),
}


def _parameter(name: str) -> Number:
    """The range of a physical parameter (``parameters.validate`` checks the relations between them)."""
    if name in SWITCHES:
        return Number(0.0, 1.0, why="a switch of the plant: 0 off, 1 on")
    if name == "slack_tension":
        return Number(-100.0, 0.0, unit="N", why="a tolerance below zero: a taut tether holds while it pulls")
    if name.startswith(("x_G", "y_G", "z_G")):
        return _HINGE
    if name in _PARAMETER_HI:
        hi, unit, why = _PARAMETER_HI[name]
        positive = name != "taut_margin"
        return Number(0.0, hi, above=positive, unit=unit, why=why)
    positive = name.startswith("J_")
    kinds = {"J": (1e3, "kg m^2", "an inertia"), "a": (1e4, "", "an added mass or inertia"),
             "b": (1e4, "", "a damping"), "C": (10.0, "", "a drag coefficient"), "A": (100.0, "m^2", "an area"),
             "D": (1e3, "N m s", "a rotational damping")}
    hi, unit, why = kinds[name[0]]
    return Number(0.0, hi, above=positive, unit=unit, why=f"{why}, at most {hi:g}")


PARAMETERS = {k: _parameter(k) for k in TABLE1 if k != "wet"}

RANGES: dict[str, Number] = {
    **{f"controller.{k}": v for k, v in CONTROLLER.items()}, **{f"sensors.{k}": v for k, v in SENSORS.items()},
    **{f"nmpc.{k}": v for k, v in NMPC.items()}, "nmpc.weights.*": NMPC_WEIGHT,
    **{f"path.{k}": v for k, v in PATH.items()}, **{f"schedule.{k}": v for k, v in SCHEDULE.items()},
    **{f"schedule.*_filter {k}": v for k, v in FILTER.items()},
    **{f"environment.{k}": v for k, v in ENVIRONMENT.items()},
    **{f"environment.waves[].{k}": v for k, v in WAVES.items()},
    **{f"parameters.{k}": v for k, v in PARAMETERS.items()},
    **{f"tether.{k}": v for k, v in TETHER.items()},
    **{f"trim --{k.replace('_', '-')}": v for k, v in TRIM.items()},
    **{f"figures --{k}": v for k, v in FIGURES.items()},
    **{f"hydro --{k}": v for k, v in HYDRO.items()},
}


def markdown() -> str:
    """The table of MODEL.md, "Ranges of the settings" (``plant.*`` take the ranges of ``parameters.*``)."""
    rows = ["| key | range | why |", "|---|---|---|"]
    rows += [f"| `{k}` | {v.describe()} | {v.why} |" for k, v in RANGES.items()]
    return "\n".join(rows) + "\n"
