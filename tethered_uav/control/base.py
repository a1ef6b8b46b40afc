"""What the simulator asks of a controller: plug in your own by writing one small class.

A controller runs every ``dt`` seconds (the plant steps at 500 Hz in between, holding its
command) and maps the time, the plant's state (names: ``Plant.names``) and the tether mode to
the command u_c = [u1 thrust N, u2, u3, u4 torques N m]. ``report(n)``, if present, gives
results-file columns it knows (``sim.columns.CONTROLLER_COLUMNS``, e.g. ``u_b_ref``) for its first
n periods; the others are written as NaN. ``examples/plug_in_controller.py`` is a template.

A controller whose period is one CasADi function can also run inside the compiled closed loop
(``sim.closed_loop``): ``CompiledController`` says what that loop asks of it (the DSVCS is one).
"""
from __future__ import annotations

from collections.abc import Callable
from typing import Protocol, runtime_checkable

import casadi as ca
import numpy as np

from ..model.layout import Layout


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
