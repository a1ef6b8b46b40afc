"""What the simulator asks of a controller: plug in your own by writing one small class.

A controller runs every ``dt`` seconds (the plant steps at 500 Hz in between, holding its
command) and maps the time, the plant's state (names: ``Plant.names``) and the tether mode to
the command u_c = [u1 thrust N, u2, u3, u4 torques N m]. ``report(n)``, if present, gives
results-file columns it knows (``sim.columns.CONTROLLER_COLUMNS``, e.g. ``u_b_ref``) for its first
n periods; the others are written as NaN. ``examples/plug_in_controller.py`` is a template.

``build`` and ``command`` check what a plug-in gives: its period ``dt`` a whole number of the
plant's steps in [plant dt, MAX_DT], its command four numbers; otherwise one ``ControllerError``
naming the controller's class.

A controller whose period is one CasADi function can also run inside the compiled closed loop
(``sim.closed_loop``): ``CompiledController`` says what that loop asks of it (the DSVCS is one).
"""
from __future__ import annotations

import inspect
import math
import numbers
from collections.abc import Callable
from typing import Protocol, runtime_checkable

import casadi as ca
import numpy as np

from ..errors import ControllerError
from ..model.layout import Layout

MAX_DT = 0.1        # s: a controller slower than 10 Hz does not hold the UAV's attitude (ranges.CONTROLLER)


@runtime_checkable
class Controller(Protocol):
    dt: float

    def __call__(self, t: float, x: np.ndarray, taut: bool) -> np.ndarray:
        """u_c for the period that starts at t."""
        ...


#: builds a controller for a plant and a scenario: ``factory(plant, sc)``
ControllerFactory = Callable[..., Controller]


@runtime_checkable
class CompiledController(Controller, Protocol):
    """A controller with a CasADi step, ``step()``: (t, x, taut, c, w, q) -> (u_c, c_next, row), with
    taut the plant's tether mode (1 taut, 0 slack), its own discrete state c (``state``), per-period
    inputs w (``inputs(k)``, one column per period k, e.g. pre-drawn sensor errors and references),
    q the plant's [p, env, act], and a row it reports
    (``row``; ``columns(rows)`` turns rows into results-file columns)."""
    state: Layout
    row: Layout

    def step(self) -> ca.Function: ...

    def initial_state(self) -> np.ndarray: ...

    def inputs(self, k: np.ndarray, errors: np.ndarray | None = None) -> np.ndarray: ...

    def columns(self, rows: np.ndarray) -> dict[str, np.ndarray]: ...


def _name(obj: object) -> str:
    return getattr(obj, "__name__", None) or type(obj).__name__


def build(factory: ControllerFactory, plant, sc) -> Controller:
    """``factory(plant, sc)``, checked: callable as ``controller(t, x, taut)``, with a period ``dt``
    of a whole number of the plant's steps ``plant.dt`` in [plant.dt, MAX_DT] s."""
    try:
        inspect.signature(factory).bind(plant, sc)
    except TypeError as err:
        raise ControllerError(f"controller {_name(factory)}: cannot be built as controller(plant, sc) ({err})") from None
    except ValueError:                  # no signature to inspect (a builtin): try it
        pass
    ctl = factory(plant, sc)
    name = type(ctl).__name__
    if not callable(ctl):
        raise ControllerError(f"controller {_name(factory)}: built {name}, which is not callable as "
                              "controller(t, x, taut)")
    dt = getattr(ctl, "dt", None)
    steps = dt / plant.dt if isinstance(dt, numbers.Real) and not isinstance(dt, bool) and math.isfinite(dt) else -1
    if not (1 - 1e-9 <= steps <= MAX_DT / plant.dt + 1e-9 and abs(steps - round(steps)) < 1e-6):
        raise ControllerError(f"controller {name}: dt = {dt!r}: expected its period in seconds, a whole number of the "
                              f"plant's {plant.dt:g} s steps in [{plant.dt:g}, {MAX_DT:g}] s")
    report = getattr(ctl, "report", None)
    if report is not None and not callable(report):
        raise ControllerError(f"controller {name}: report = {report!r} is not a method report(n)")
    return ctl


def command(ctl: Controller, t: float, x: np.ndarray, taut: bool) -> np.ndarray:
    """``ctl(t, x, taut)`` as four floats [u1, u2, u3, u4]; a ControllerError names a bad command."""
    u = ctl(t, x, taut)
    try:
        out = np.asarray(u, dtype=float)
    except (TypeError, ValueError):
        out = None
    if out is None or out.shape != (4,):
        what = f"shape {out.shape}" if out is not None else repr(u)[:60]
        raise ControllerError(f"controller {type(ctl).__name__}: returned {what} at t = {t:g} s; expected four "
                              "numbers [u1 thrust N, u2, u3, u4 torques N m]")
    return out
