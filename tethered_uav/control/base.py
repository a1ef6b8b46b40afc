"""What the simulator asks of a controller: plug in your own by writing one small class.

A controller runs every ``dt`` seconds (the plant steps at 500 Hz in between, holding its
command) and maps the time, the plant's state (names: ``Plant.names``) and the tether mode to
the command u_c = [u1 thrust N, u2, u3, u4 torques N m]. ``report(n)``, if present, gives
results-file columns it knows (``sim.columns.CONTROLLER_COLUMNS``, e.g. ``u_b_ref``) for its first
n periods; the others are written as NaN. ``examples/plug_in_controller.py`` is a template.
"""
from __future__ import annotations

from collections.abc import Callable
from typing import Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class Controller(Protocol):
    dt: float

    def __call__(self, t: float, x: np.ndarray, taut: bool) -> np.ndarray:
        """u_c for the period that starts at t."""
        ...


#: builds a controller for a plant and a scenario: ``factory(plant, sc)``
ControllerFactory = Callable[..., Controller]
