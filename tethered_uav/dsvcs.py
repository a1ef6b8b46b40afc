"""The DSVCS as a plant controller: its settings, references, pre-drawn sensor errors and state.

Runs at the controller rate (50 Hz) inside ``Plant.run``. The step itself (measurements, heading
and heave filters, (46), the coupling state machine, (66), the laws (53)/(58)/(65), integrators
with anti-windup) is defined once, as the CasADi function ``closed_loop.controller_step``, which
the compiled closed loop also uses. Measured signals carry the pre-drawn, seeded errors of
``sensors``; the rates and the UAV's velocity come from the GPS/INS without error (MODEL.md).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .controller import Gains, laws
from .references import Schedule
from .sensors import SensorSpec, draw

LOGGED = ("u_b_ref", "u_b0", "r_ref", "z_u_ref", "varphi_ref", "velocity_mode")


@dataclass
class DSVCS:
    """Callable as ``controller(t, x, taut)`` for ``Plant.run``."""
    plant: object
    schedule: Schedule
    t_end: float = 100.0
    dt: float = 0.02
    sensors: SensorSpec = SensorSpec()
    seed: int = 0
    gains: Gains = Gains()
    blend_time: float = 0.1          # s, smooth transition between the two outer-loop laws
    couple_margin: float = 0.05      # m, r within this of l counts as taut (2.5 times mav(r))
    decouple_margin: float = 0.15    # m, r shorter than l by this counts as slack
    windup_band: float = 0.2         # m/s, the u_b error is integrated only inside this band
    tau_T: float = 0.1               # s, low-pass of the tension estimate
    tau_a: float = 0.2               # s, low-pass of the buoy's acceleration in (46), (53), (58)'s
                                     # alpha and varphi rows (its u_r row and v_b_dot take it unfiltered)
    tau_heave: float = 0.05          # s, low-pass of the buoy's heave rate in the (46) feedforward
    tilt_ff: float = 0.7             # weight of the tilt-rate feedforward under the position law (53)
    tau_yaw: float = 0.15            # s, lag of the buoy's heading behind the tether azimuth
    tau_psi: float = 20.0            # s, averaging of the measured heading's rest (heading_filter)
    log: list = field(default_factory=list)

    def __post_init__(self):
        from . import closed_loop as cl      # the one definition of the control step, in CasADi
        self.L = laws(self.gains)
        n = int(np.ceil(self.t_end / self.dt)) + 2
        self.refs = self.schedule.run(np.arange(n) * self.dt)
        self.errors = draw(self.sensors, n, self.seed)
        self.k = 0
        self._cl, self._layout = cl, cl.layouts(self.plant)
        self._step = cl.controller_step(self.plant, self, self._layout).expand()
        self._z = np.zeros(self._layout.z.size)
        self._layout.z.split(self._z)["first"][:] = 1.0
        self._q = cl.constants(self.plant)

    def __call__(self, t: float, x: np.ndarray, taut: bool) -> np.ndarray:
        """One control period: ``closed_loop.controller_step`` on the plant state x, with the
        controller's own state carried from call to call."""
        k = self.k
        self.k += 1
        self._layout.z.split(self._z)["x"][:] = x
        w = self._cl.step_inputs(self.plant, self, np.array([k]), self.errors)
        u, z, row = (np.asarray(v).ravel() for v in self._step(self._z, w, self._q))
        self._z = z
        R = self._layout.row.split(row)
        kc = min(k, len(self.errors) - 1)
        self.log.append({"t": t, **{r: self.refs[r][kc] for r in LOGGED}, "alpha_ref": R["alpha_ref"][0],
                         "cmd": R["cmd"], "u": u, "T_hat": R["T_hat"][0], "w": R["w"][0]})
        return u
