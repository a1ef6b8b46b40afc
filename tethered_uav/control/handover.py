"""The NMPC in the loop: the DSVCS approaches and couples, the NMPC tows, and back on slack.

``NMPCController`` is a controller (``control.base``) that runs a DSVCS every period (its
filters, coupling state machine and tension estimate stay current) and hands the UAV to the
NMPC (``nmpc.RTI``) while the tether is taut and the DSVCS's velocity law is fully engaged
(its blend weight w = 1, Section 3.2) for ``warmup`` seconds, the RTI iterating in the shadow
meanwhile: the hand-over. When the tether goes slack the DSVCS
takes the UAV back at once (it pulls the tether taut again, Section 3.2); the NMPC keeps its
last solution and resumes from it, advanced by the periods it missed. The NMPC reads the plant
state without sensor errors and the actuators' state from the commands it has sent through the
motor lag of Section 4.1 (MODEL.md, "NMPC"). A period whose QP fails takes the DSVCS's command,
clipped to the NMPC's thrust and torque bounds.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .dsvcs import DSVCS, ROW
from .nmpc import ACTIVITY, OCP, RTI, Settings

IN_CHARGE = ("dsvcs", "nmpc")


@dataclass
class NMPCController:
    """DSVCS until coupled, the NMPC after (``Settings``); callable as ``controller(t, x, taut)``."""
    dsvcs: DSVCS
    settings: Settings = Settings()
    u_a0: np.ndarray | None = None      # the actuators at t = 0 (default hover, m_u g)
    path: object | None = None          # a guidance.Guidance (the DSVCS a guidance.Guided on it)
    in_charge: list = field(default_factory=list)
    handovers: list = field(default_factory=list)

    def __post_init__(self):
        self.plant, self.dt = self.dsvcs.plant, self.dsvcs.dt
        self.seed, self.sensors, self.t_end = self.dsvcs.seed, self.dsvcs.sensors, self.dsvcs.t_end
        self.ocp = OCP(self.plant, self.settings)
        self.rti = RTI(self.ocp, self.dt)
        pl = self.plant
        self.u_a = np.array([pl.params["m_u"] * pl.params["g"], 0, 0, 0]) if self.u_a0 is None else \
            np.asarray(self.u_a0, float).copy()
        self._lag = 1.0 - np.exp(-self.dt / pl.act[0])          # the lag's exact step for a held command
        names = list(pl.model.manifest["state_slack"])
        self._taut_idx = [names.index(n) for n in pl.model.manifest["state_taut"]]
        self._w = ROW.slices["w"].start
        self._missed, self._since, self._applied = 0, 0.0, []
        self.t_handover: float | None = None                     # the NMPC's first period in charge (None: not yet)

    def q(self, t: float) -> np.ndarray:
        """[p, env, act] for the prediction: the environment at t held over the horizon, its wave
        amplitudes zeroed unless ``wave_preview``."""
        env = self.plant.env_at(t).copy()
        if not self.settings.wave_preview:
            env[:self.plant.model.n_waves] = 0.0
        return np.concatenate([self.plant.p, env, self.plant.act])

    def refs(self, t: float) -> np.ndarray:
        """The references at the nodes (``nmpc.REFS``): u_b_bar, varphi_bar, z_u_bar (plus ``z_u_offset``), and on a path
        the point (x, y) the buoy would reach at the path's speed from its present projection and the
        path's unit direction (c_x, c_y) there (the line of the cross-track cost); varphi_bar is then
        the guidance's present (filtered) course, held over the horizon."""
        o = self.ocp
        tk = t + o.h * np.arange(o.s.N + 1)
        r = self.dsvcs.refs
        k = np.minimum(np.round(tk / self.dt).astype(int), len(r["u_b_ref"]) - 1)
        varphi = np.asarray(r["varphi_ref"])[k]
        xy, c = np.zeros((2, len(tk))), np.zeros((2, len(tk)))
        if self.path is not None and self.path.log["t"]:
            xy, chi = self.path.ahead(tk)
            chi = chi[0] + np.cumsum(np.r_[0.0, (np.diff(chi) + np.pi) % (2 * np.pi) - np.pi])     # unwrapped
            varphi[:] = varphi[0] + (chi - chi[0] if self.settings.course_preview else 0.0)
            c = np.vstack([np.cos(chi), np.sin(chi)])
        z_u = np.asarray(r["z_u_ref"])[k] + self.settings.z_u_offset * self.offset_share(tk)
        return np.vstack([np.asarray(r["u_b_ref"])[k], varphi, z_u, xy, c])

    def offset_share(self, tk: np.ndarray) -> np.ndarray:
        """The share of ``z_u_offset`` in force at the times tk: 1 without a ramp; with ``z_u_offset_ramp``, 0
        until the NMPC's first hand-over, then a smoothstep over the ramp's time (no step in the altitude
        reference when the NMPC takes the UAV)."""
        ramp = self.settings.z_u_offset_ramp
        if ramp <= 0:
            return np.ones_like(tk)
        if self.t_handover is None:
            return np.zeros_like(tk)
        s = np.clip((tk - self.t_handover) / ramp, 0.0, 1.0)
        return s * s * (3.0 - 2.0 * s)

    def __call__(self, t: float, x: np.ndarray, taut: bool) -> np.ndarray:
        u = self.dsvcs(t, x, taut)
        engaged = bool(taut) and self.dsvcs.rows[-1][self._w] >= 1.0 - 1e-12
        self._since = (self._since + self.dt) if engaged else 0.0
        mine = engaged and self._since > self.settings.warmup - 1e-9
        if mine and self.t_handover is None:
            self.t_handover = float(t)
        if engaged:
            if self._missed:
                for _ in range(self._missed):
                    self.rti.shift()
            x_hat = np.concatenate([np.asarray(x)[self._taut_idx], self.u_a])
            u_n, ok = self.rti.step(x_hat, t, self.refs(t), self.q(t), guess_u=u if self.rti.w is None else None)
            self._applied.append(int(mine))
            if mine:                                                # a failed QP: the DSVCS's command
                u = u_n if ok else np.clip(u, self.ocp.lbw[self.ocp.nx:self.ocp.nx + 4],
                                           self.ocp.ubw[self.ocp.nx:self.ocp.nx + 4])   # within the bounds
            self._missed = 0
        elif self.rti.w is not None:
            self._missed += 1
        last = self.in_charge[-1] if self.in_charge else 0
        if mine != last:
            self.handovers.append([float(t), "dsvcs->nmpc" if mine else "nmpc->dsvcs"])
        self.in_charge.append(int(mine))
        sat = np.array([min(max(u[0], 0.0), self.plant.act[1]), *u[1:]])
        self.u_a = self.u_a + self._lag * (sat - self.u_a)      # Section 4.1's motor lag
        return u

    def report(self, n: int) -> dict[str, np.ndarray]:
        """The DSVCS's columns (references; its tilt commands only while it is in charge)."""
        cols = self.dsvcs.report(n)
        mine = np.array(self.in_charge[:n], bool)
        for k in ("phi_u_cmd", "theta_u_cmd"):
            cols[k] = np.where(mine, np.nan, cols[k])
        return cols

    def solver_stats(self) -> dict:
        """What the results JSON records: settings, hand-overs, and per NMPC period the solve time,
        QP iterations, success and which constraints were active."""
        s = self.rti.stats
        ms = np.array(s.solve_ms)
        act = np.array(s.active, bool).reshape(-1, len(ACTIVITY))
        return {"settings": self.settings.record(), "handovers": self.handovers,
                "periods": len(ms), "failed_qps": int(np.sum(~np.array(s.success, bool))), "failures": s.failures,
                "solve_ms_median": float(np.median(ms)) if len(ms) else None,
                "solve_ms_p99": float(np.percentile(ms, 99)) if len(ms) else None,
                "solve_ms_max": float(ms.max()) if len(ms) else None,
                "active_share": {k: float(act[:, i].mean()) if len(act) else 0.0 for i, k in enumerate(ACTIVITY)},
                "per_period": {"t": [round(v, 4) for v in s.t], "applied": self._applied,
                               "solve_ms": [round(v, 4) for v in s.solve_ms],
                               "cpu_ms": [round(v, 4) for v in s.cpu_ms],
                               "qp_ms": [round(v, 4) for v in s.qp_ms], "qp_iterations": s.iterations,
                               "success": [int(v) for v in s.success],
                               "active": {k: act[:, i].astype(int).tolist() for i, k in enumerate(ACTIVITY)}}}


def violations(columns: dict[str, np.ndarray], meta: dict, u1_max: float) -> list[str]:
    """What a run with the NMPC broke, from its results (columns and JSON): while the NMPC was in
    charge, a thrust or torque command outside its bounds or a tilt beyond tilt_max; from the first
    hand-over on, a slack tether (30) or a buoy out of the water (32). Empty if none."""
    s = meta["solver"]
    st = s["settings"]
    t, pp = np.asarray(columns["t"]), s["per_period"]
    tk = np.asarray(pp["t"])[np.asarray(pp["applied"], bool)]
    mine = np.isin(np.round(t, 4), np.round(tk, 4))
    out = []
    if not len(tk):
        return ["the NMPC never took over"]
    u = np.column_stack([columns[f"u{i}_cmd"] for i in range(1, 5)])[mine]
    tq = np.asarray(st["torque_max"])
    checks = {"thrust below 0": u[:, 0] < 0, f"thrust above {u1_max:g} N": u[:, 0] > u1_max,
              "torque beyond its bound": np.any(np.abs(u[:, 1:]) > tq, axis=1),
              f"tilt beyond {np.degrees(st['tilt_max']):g} deg": (np.abs(columns["phi_u"][mine]) > st["tilt_max"])
              | (np.abs(columns["theta_u"][mine]) > st["tilt_max"])}
    after = t >= tk[0]
    checks["slack tether after the hand-over (30)"] = (np.asarray(columns["coupled"]) < 1) & after
    checks["buoy out of the water (32)"] = (np.asarray(columns["immersed_volume"]) <= 0) & after
    for what, bad in checks.items():
        if np.any(bad):
            at = t[mine][bad] if len(bad) == mine.sum() else t[bad]
            out.append(f"{what} at t = {at[0]:.2f} s ({int(np.sum(bad))} samples)")
    return out
