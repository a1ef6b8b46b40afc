"""The DSVCS as a plant controller: measurements, references, integrators, mode blending.

Runs at the controller rate (50 Hz) inside ``Plant.run``. Measured signals carry the
pre-drawn, seeded errors of ``sensors``; the rates and the UAV's velocity come from the
GPS/INS and are taken without error (MODEL.md). The integrals of the tracking errors are its
discrete state.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .controller import Gains, alpha_bar, laws
from .references import Schedule
from .sensors import SIGNALS, SensorSpec, buoy_from_uav, draw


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
    blend_time: float = 0.5          # s, smooth transition between the two outer-loop laws
    couple_margin: float = 0.05      # m, r within this of l counts as taut (2.5 times mav(r))
    decouple_margin: float = 0.15    # m, r shorter than l by this counts as slack
    windup_band: float = 0.2         # m/s, the u_b error is integrated only inside this band
    tau_T: float = 0.1               # s, low-pass of the tension estimate
    tau_a: float = 0.2               # s, low-pass of the buoy's acceleration estimate
    tau_heave: float = 0.1           # s, low-pass of the buoy's heave rate in the (46) feedforward
    tau_psi: float = 5.0             # s, low-pass of the buoy's heading relative to the tether
    log: list = field(default_factory=list)

    def __post_init__(self):
        self.L = laws(self.gains)
        self.names = self.plant.names
        n = int(np.ceil(self.t_end / self.dt)) + 2
        self.refs = self.schedule.run(np.arange(n) * self.dt)
        self.errors = draw(self.sensors, n, self.seed)
        self.I_dc, self.I_cp, self.I_att = np.zeros(3), np.zeros(3), np.zeros(3)
        self.k = 0
        self.coupled, self.ramp = False, 0.0
        self.tilt_prev = None
        self.v_prev = None
        self.vb_prev, self.a_b = None, np.zeros(3)
        self.u1_est = 0.0
        self.T_hat = 0.0
        self.dpsi = None
        self.vz_b = 0.0
        m = self.plant.model
        self._ez, self._te = m["body_z_axis"], m["tension_estimate"]
        self._alpha_bar = alpha_bar()

    def _true(self, x, *names):
        return np.array([x[self.names.index(n)] for n in names])

    def _weight(self, mode: int, r: float) -> float:
        """The coupling state machine. On a velocity request the position law first pulls the
        tether to length (r_bar = l); once r reaches l (within couple_margin) the system counts as
        coupled and the velocity law takes over; if r falls below l - decouple_margin it counts
        as decoupled and the position law takes back. The weight ramps over blend_time and is
        smoothed (smoothstep), the fast and smooth transition of Section 3.2."""
        l = self.plant.params["l"]
        if r >= l - self.couple_margin:
            self.coupled = True
        elif r < l - self.decouple_margin:
            self.coupled = False
        target = 1.0 if (mode and self.coupled) else 0.0
        step = self.dt / self.blend_time
        self.ramp = min(max(self.ramp + np.clip(target - self.ramp, -step, step), 0.0), 1.0)
        return self.ramp * self.ramp * (3 - 2 * self.ramp)

    def _estimate_tension(self, X1, psi_b, Xi, v_u, w):
        """(66), second case (the UAV's body-z balance, regular at alpha = pi/2), from the INS
        acceleration (difference of velocities) and the lag-modelled thrust, low-passed with
        tau_T; zero while the tether is slack (velocity law not engaged)."""
        if self.v_prev is None:
            self.v_prev = v_u
        dw_u = float(np.dot(np.asarray(self._ez(Xi)).ravel(), (v_u - self.v_prev) / self.dt))
        self.v_prev = v_u
        T_uav = float(np.asarray(self._te(X1, psi_b, Xi, 0.0, 0.0, dw_u, self.u1_est, 0.0, self.plant.p)[0])[1, 0])
        target = max(T_uav, 0.0) if w > 0 else 0.0
        self.T_hat += self.dt / (self.tau_T + self.dt) * (target - self.T_hat)

    def _heading(self, psi_b: float, varphi: float) -> float:
        """Complementary heading filter: the buoy's heading relative to the tether's azimuth,
        d = psi_b - varphi, varies slowly (the buoy aligns with its pull), so it is low-passed
        (first order, tau_psi) and added back to the precise varphi. The 5 deg heading noise then
        no longer enters the surge u_b at the loop's bandwidth (MODEL.md)."""
        d = (psi_b - varphi + np.pi) % (2 * np.pi) - np.pi
        if self.dpsi is None:
            self.dpsi = d
        e = (d - self.dpsi + np.pi) % (2 * np.pi) - np.pi
        self.dpsi += self.dt / (self.tau_psi + self.dt) * e
        return varphi + self.dpsi

    def __call__(self, t: float, x: np.ndarray, taut: bool) -> np.ndarray:
        k = min(self.k, len(self.errors) - 1)
        self.k += 1
        err = dict(zip(SIGNALS, self.errors[k]))
        meas = lambda n: x[self.names.index(n)] + err[n]                     # noqa: E731
        ref = {key: v[k] for key, v in self.refs.items()}
        X1 = np.array([meas("r"), meas("alpha"), meas("varphi")])
        X2 = self._true(x, "r_d", "alpha_d", "varphi_d")
        psi_b = self._heading(meas("psi_b"), X1[2])
        a = self.plant.aux(x, t)
        r_u = a["r_u"] + np.array([err["x_u"], err["y_u"], err["z_u"]])
        r_b, v_b = buoy_from_uav(r_u, a["v_u"], *X1, *X2)                      # (9), (10)
        u_b = np.cos(psi_b) * v_b[0] + np.sin(psi_b) * v_b[1]
        if self.vb_prev is None:
            self.vb_prev = v_b
        self.a_b += self.dt / (self.tau_a + self.dt) * ((v_b - self.vb_prev) / self.dt - self.a_b)
        self.vb_prev = v_b
        self.vz_b += self.dt / (self.tau_heave + self.dt) * (v_b[2] - self.vz_b)
        dv_b = -np.sin(psi_b) * self.a_b[0] + np.cos(psi_b) * self.a_b[1]
        a_bar = np.asarray(self._alpha_bar([ref["z_u_ref"], r_b[2], ref["r_ref"]],                       # (46)
                                           [ref["z_u_dot"], self.vz_b, ref["r_dot"]],
                                           [ref["z_u_ddot"], self.a_b[2], ref["r_ddot"]])).ravel()
        alpha_bar = a_bar[0]
        R = np.array([[ref["r_ref"], ref["r_dot"], ref["r_ddot"]], a_bar,
                      [ref["varphi_ref"], ref["varphi_dot"], ref["varphi_ddot"]]])
        w = self._weight(int(ref["velocity_mode"]), X1[0])
        Xi = np.array([meas("phi_u"), meas("theta_u"), meas("psi_u")])
        self._estimate_tension(X1, psi_b, Xi, a["v_u"], w)
        out = self.L["outer"](X1, X2, u_b, psi_b, dv_b, self.a_b, R, [ref["u_b_ref"], ref["u_b_dot"]],
                              self.I_dc, self.I_cp, self.T_hat, w, meas("psi_u"), self.plant.p)
        cmd, e_dc, e_cp = (np.asarray(o).ravel() for o in out[:3])
        self.I_dc += self.dt * e_dc * (1 - w)
        e_cp = e_cp.copy()
        if abs(e_cp[0]) > self.windup_band:          # anti-windup while the surge command is bounded
            e_cp[0] = 0.0
        self.I_cp += self.dt * e_cp * w
        Xi_d = self._true(x, "phi_u_d", "theta_u_d", "psi_u_d")
        tilt_c = cmd[1:3]
        tilt_rate = (tilt_c - self.tilt_prev) / self.dt if self.tilt_prev is not None else np.zeros(2)
        self.tilt_prev = tilt_c
        Xi_ref = np.array([[tilt_c[0], tilt_rate[0], 0], [tilt_c[1], tilt_rate[1], 0], R[2]])   # (47)
        tq, e_a = (np.asarray(o).ravel() for o in self.L["attitude"](Xi, Xi_d, Xi_ref, self.I_att, X1, self.T_hat,
                                                                     self.plant.p))
        self.I_att += self.dt * e_a
        u = np.concatenate([[cmd[0]], tq])
        self.u1_est += self.dt / (self.plant.act[0] + self.dt) * (cmd[0] - self.u1_est)   # motor lag model
        self.log.append({"T_hat": self.T_hat, "t": t, "alpha_ref": alpha_bar, "u_b": u_b, "w": w, **{k2: ref[k2] for k2 in (
            "u_b_ref", "u_b0", "r_ref", "z_u_ref", "varphi_ref", "velocity_mode")}, "cmd": cmd.copy(), "u": u})
        return u
