"""A controller of your own in one small class: hold the UAV where it starts.

A controller is anything with a period ``dt`` and ``__call__(t, x, taut) -> u_c``
(``tethered_uav.control.base.Controller``); ``x`` is the plant state by ``plant.names``, and
``plant.aux(x, t)`` gives the UAV's position and velocity in W (generated from (9)). This one
is a PD altitude hold with level attitude, run on scenario C1's start (the tether slack).
``report(n)`` is optional: it adds columns that the results file knows, here the altitude reference.

    python examples/plug_in_controller.py [DURATION]
"""
from __future__ import annotations

import sys

import numpy as np

import tethered_uav as tu


class AltitudeHold:
    """Thrust from a PD law on the UAV's height, torques from PD laws on its attitude angles."""

    dt = 0.02

    def __init__(self, plant, sc, k_z: float = 4.0, d_z: float = 4.0, k_att: float = 2.0, d_att: float = 0.6):
        self.plant, self.gains = plant, (k_z, d_z, k_att, d_att)
        self.z_ref: float | None = None
        self.n = 0

    def __call__(self, t: float, x: np.ndarray, taut: bool) -> np.ndarray:
        k_z, d_z, k_att, d_att = self.gains
        aux = self.plant.aux(x, t)
        z, w = aux["r_u"][2], aux["v_u"][2]
        self.z_ref = z if self.z_ref is None else self.z_ref
        self.n += 1
        m, g = self.plant.params["m_u"], self.plant.params["g"]
        s = dict(zip(self.plant.names, x))
        thrust = m * (g + k_z * (self.z_ref - z) - d_z * w) / (np.cos(s["phi_u"]) * np.cos(s["theta_u"]))
        torques = [-k_att * s[a] - d_att * s[a + "_d"] for a in ("phi_u", "theta_u", "psi_u")]
        return np.array([thrust, *torques])

    def report(self, n: int) -> dict[str, np.ndarray]:
        return {"z_u_ref": np.full(n, self.z_ref)}


if __name__ == "__main__":
    duration = float(sys.argv[1]) if len(sys.argv) > 1 else 10.0
    res = tu.run("C1", duration=duration, controller=AltitudeHold)
    dz = res["z_u"] - res["z_u_ref"]
    print(f"{res.status}: {len(res['t'])} steps, max |z_u - z_u_ref| = {np.max(np.abs(dz)):.3f} m")
