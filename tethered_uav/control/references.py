"""Reference-signal preprocessing (paper Sec. 3.2.1, eqs. (46)-(47)) and the C1 setpoint schedule.

The smoothing filters are unit-DC-gain low-passes

    y^(n) + a_1 y^(n-1) + ... + a_n y = a_n u

realised in controllable canonical form with the state x = [y, y', ..., y^(n-1)], so the
first and second derivatives of the smoothed reference are read directly off the filter
states.  They are discretised exactly for a zero-order-hold input (matrix exponential), so a
step of the raw setpoint that falls on the grid is reproduced without discretisation error.

The C1 schedule (setpoint times, values, filter orders and bandwidths) was read off the
authors' reference run ../shared/reference/C1.csv -- see MODEL.md, "Setpoint schedule of C1".  Note: the
fitted filters differ from the paper's text ("fourth-order for r, second-order for u_b"):
r and z_u use (s/2+1)^-4, u_b uses (3s+1)^-3, and the azimuth uses (8s+1)^-3 on a step
0 -> 360 deg (not a ramp).
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from math import comb, pi

import casadi as ca
import numpy as np

__all__ = ["LowPass", "ScheduleC1Params", "Schedule", "C1Schedule", "alpha_bar"]

ALPHA_BAR_MAX = np.radians(80.0)    # (46) bounded away from alpha = 90 deg, where varphi is singular


def _expm(M: np.ndarray) -> np.ndarray:
    """exp(M) by scaling and squaring with a Taylor series (numpy only, no SciPy at run time):
    M / 2^s of 1-norm <= 1/4, 20 terms (remainder below 1e-30), then s squarings."""
    norm = np.linalg.norm(M, 1)
    s = int(np.ceil(np.log2(norm / 0.25))) if norm > 0.25 else 0
    A = M / 2.0**s
    E = term = np.eye(len(M))
    for k in range(1, 20):
        term = term @ A / k
        E = E + term
    for _ in range(s):
        E = E @ E
    return E


def _denominator(order: int, omega_n: float, zeta: float | None) -> np.ndarray:
    """Monic denominator coefficients [1, a_1, ..., a_n] (highest power first)."""
    if order < 1:
        raise ValueError("order must be >= 1")
    if omega_n <= 0:
        raise ValueError("omega_n must be > 0")
    if zeta is None:  # critically damped: (s + w)^n
        return np.array([comb(order, k) * omega_n**k for k in range(order + 1)], float)
    if zeta <= 0:
        raise ValueError("zeta must be > 0")
    # (s^2 + 2 zeta w s + w^2)^(n//2) * (s + w)^(n % 2)
    den = np.array([1.0])
    for _ in range(order // 2):
        den = np.polymul(den, [1.0, 2.0 * zeta * omega_n, omega_n**2])
    if order % 2:
        den = np.polymul(den, [1.0, omega_n])
    return np.asarray(den, float)


class LowPass:
    """Unit-DC-gain low-pass of order ``order`` with fixed step ``dt`` (ZOH-exact).

    ``zeta=None`` -> critically damped ``omega_n^n/(s+omega_n)^n``; a float ``zeta`` ->
    cascade of second-order sections ``omega_n^2/(s^2+2 zeta omega_n s+omega_n^2)`` (one extra
    first-order pole ``omega_n/(s+omega_n)`` for odd orders).  ``LowPass.butterworth`` gives
    the Butterworth form.  ``step(u)`` holds ``u`` for one step ``dt`` and returns
    ``(y, y_dot, y_ddot)`` at the end of the step.
    """

    def __init__(self, order: int, omega_n: float, zeta: float | None = None, dt: float = 0.002,
                 den: np.ndarray | None = None):
        if dt <= 0:
            raise ValueError("dt must be > 0")
        self.order = int(order)
        self.omega_n = float(omega_n)
        self.zeta = zeta
        self.dt = float(dt)
        self.den = np.asarray(den, float) if den is not None else _denominator(self.order, self.omega_n, zeta)
        if len(self.den) != self.order + 1:
            raise ValueError("denominator length must be order+1")
        self.den = self.den / self.den[0]
        n = self.order
        a = self.den[1:]                       # a_1..a_n
        A = np.zeros((n, n))
        A[:-1, 1:] = np.eye(n - 1)
        A[-1, :] = -a[::-1]                    # x_n' = -a_n x_1 - ... - a_1 x_n + a_n u
        B = np.zeros(n)
        B[-1] = a[-1]
        self.A, self.B = A, B
        M = np.zeros((n + 1, n + 1))
        M[:n, :n] = A
        M[:n, n] = B
        E = _expm(M * self.dt)
        self.Ad, self.Bd = E[:n, :n], E[:n, n]
        self.x = np.zeros(n)
        self._u = 0.0

    @classmethod
    def butterworth(cls, order: int, omega_c: float, dt: float) -> "LowPass":
        from scipy.signal import butter
        _, a = butter(order, omega_c, analog=True)
        return cls(order, omega_c, None, dt, den=a)

    def reset(self, y0: float = 0.0) -> None:
        """Rest at ``y0`` (all derivatives zero; input assumed equal to ``y0``)."""
        self.x = np.zeros(self.order)
        self.x[0] = float(y0)
        self._u = float(y0)

    def derivatives(self, u: float | None = None) -> tuple[float, float, float]:
        """(y, y_dot, y_ddot) of the current state, with input ``u`` held (defaults to last)."""
        u = self._u if u is None else float(u)
        y, yd, ydd = self.rates(self.x, u)
        return float(y), float(yd), float(ydd)

    def rates(self, x: np.ndarray, u) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(y, y_dot, y_ddot) of states x (shape (order,) or (order, M)) with inputs u held."""
        xdot = self.A @ x + np.multiply.outer(self.B, u)     # = [y', y'', ..., y^(n)]
        if self.order >= 3:
            ydd = x[2]
        elif self.order == 2:
            ydd = xdot[1]                     # uses the held input
        else:
            ydd = -self.den[1] * xdot[0]      # order 1, input assumed constant
        return x[0], xdot[0], ydd

    def states(self, u: np.ndarray, every: int = 1) -> np.ndarray:
        """The states after 0, every, 2 every, ... of the steps with inputs u (one a step, len(u)
        a multiple of every) from the current state, shape (order, len(u) // every + 1); the
        filter itself is not advanced. Exact for the held inputs, to rounding."""
        U = np.asarray(u, float).reshape(-1, every)
        G = np.empty((self.order, every))              # Ad^(every-1-j) Bd: input j's part of a group
        G[:, -1] = self.Bd
        for j in range(every - 2, -1, -1):
            G[:, j] = self.Ad @ G[:, j + 1]
        return _scan(np.linalg.matrix_power(self.Ad, every), self.x, G @ U.T)

    def step(self, u: float) -> tuple[float, float, float]:
        self._u = float(u)
        self.x = self.Ad @ self.x + self.Bd * self._u
        return self.derivatives(self._u)

    def step_response(self, t: np.ndarray) -> np.ndarray:
        """Continuous unit-step response from rest at 0 (exact, for checking)."""
        n = self.order
        M = np.zeros((n + 1, n + 1))
        M[:n, :n] = self.A
        M[:n, n] = self.B
        z0 = np.zeros(n + 1)
        z0[n] = 1.0
        return np.array([(_expm(M * ti) @ z0)[0] for ti in np.atleast_1d(t)])


def _scan(A: np.ndarray, x0: np.ndarray, C: np.ndarray) -> np.ndarray:
    """x_0, ..., x_M of x_(k+1) = A x_k + C[:, k] as a prefix scan: log2(M) matrix products."""
    X = np.empty((len(x0), C.shape[1] + 1))
    X[:, 0], X[:, 1:] = x0, C
    P, d = A, 1
    while d < X.shape[1]:                 # X[:, k] = sum of A^(k-m) X0[:, m] over the last 2d m
        X[:, d:] += P @ X[:, :-d]
        P, d = P @ P, 2 * d
    return X


@lru_cache(maxsize=None)
def alpha_bar() -> ca.Function:
    """(46) alpha_bar = asin((z_u_bar - z_b) / r_bar) and its first two time derivatives (by AD)
    from s = [z_u_bar, z_b, r_bar] and the rates of s: the reference's feedforward. Bounded to
    +-ALPHA_BAR_MAX, with zero rates while bounded."""
    s, s_d, s_dd = ca.SX.sym("s", 3), ca.SX.sym("s_d", 3), ca.SX.sym("s_dd", 3)
    a = ca.asin((s[0] - s[1]) / s[2])
    J = ca.jacobian(a, s)
    a_d = J @ s_d
    a_dd = ca.jacobian(a_d, s) @ s_d + J @ s_dd
    ratio, bound = (s[0] - s[1]) / s[2], np.sin(ALPHA_BAR_MAX)
    inside = ca.fabs(ratio) < bound
    out = ca.if_else(inside, ca.vertcat(a, a_d, a_dd), ca.vertcat(ca.sign(ratio) * ALPHA_BAR_MAX, 0, 0))
    return ca.Function("alpha_bar", [s, s_d, s_dd], [out], ["s", "s_d", "s_dd"], ["alpha_bar"])


@dataclass(frozen=True)
class ScheduleC1Params:
    """Setpoint times/values (paper frame, z = 0 at mean water level) and filter parameters.

    Values read off ../shared/reference/C1.csv (MODEL.md, "Setpoint schedule of C1")."""
    # hover -> reposition
    r_hover: float = 3.5            # m, r_0 on [0, t_reposition)
    z_u_hover: float = 2.5224       # m, z_u0 on [0, t_reposition)  (12.5224 in the file's frame)
    t_reposition: float = 1.0       # s
    r_approach: float = 6.7         # m, r_0 on [t_reposition, t_velocity)  (= l - 0.3)
    z_u_pull: float | None = 5.01225   # m, z_u0 from t_reposition, read off C1 (= draft + l sin 45 deg);
                                       # None: scenarios.run.setup puts it 45 deg above the floating draft
    # velocity mode
    t_velocity: float = 10.0        # s, velocity_mode 0 -> 1 and u_b0 0 -> 5
    r_pull: float = 7.0             # m, r_0 from t_velocity (= tether length l)
    u_b_setpoint: float = 5.0       # m/s
    t_couple: float = 12.49         # s, u_b filter starts (first taut tether; latched)
    # azimuth
    t_azimuth: float = 35.002       # s, varphi_0 steps 0 -> varphi_final (35 s + one 500 Hz step)
    varphi_final: float = 2.0 * pi  # rad
    varphi_rate: float = 0.0        # rad/s; 0: a step at t_azimuth (C1), > 0: a ramp (Section 4.4)
    # filters: (order, omega_n [rad/s], zeta or None = critically damped)
    r_filter: tuple = (4, 2.0, None)
    z_filter: tuple = (4, 2.0, None)
    u_filter: tuple = (3, 1.0 / 3.0, None)
    varphi_filter: tuple = (3, 0.125, None)


_EPS = 1e-9


class Schedule:
    """Raw setpoints and their smoothed references for a piecewise-constant schedule."""

    def __init__(self, params: ScheduleC1Params | None = None):
        self.p = params if params is not None else ScheduleC1Params()
        if self.p.z_u_pull is None:
            raise ValueError("schedule: z_u_pull is not set (scenarios.run.setup puts it 45 deg above the "
                             "floating buoy; give it in [schedule] to fix it)")

    @classmethod
    def C1(cls) -> "Schedule":
        return cls(ScheduleC1Params())

    def raw(self, t: float) -> dict:
        """Raw setpoints at time t: u_b0 (as commanded), u_b0_filter_input (gated by coupling),
        r_0, z_u0 (paper frame), varphi_0 (rad), velocity_mode (0/1)."""
        return {k: v.item() for k, v in self.raw_at(np.asarray(t, float)).items()}

    def raw_at(self, t: np.ndarray) -> dict[str, np.ndarray]:
        """``raw`` at every time of the array t (arrays of t's shape)."""
        p = self.p
        vel = t >= p.t_velocity - _EPS
        u_b0 = np.where(vel, p.u_b_setpoint, 0.0)
        u_in = np.where(t >= p.t_couple - _EPS, u_b0, 0.0)
        early = t < p.t_reposition - _EPS
        r0 = np.where(early, p.r_hover, np.where(vel, p.r_pull, p.r_approach))
        z0 = np.where(early, p.z_u_hover, p.z_u_pull)
        if p.varphi_rate > 0:
            phi0 = np.minimum(np.maximum(t - p.t_azimuth, 0.0) * p.varphi_rate, p.varphi_final)
        else:
            phi0 = np.where(t >= p.t_azimuth - _EPS, p.varphi_final, 0.0)
        return {"u_b0": u_b0, "u_b0_filter_input": u_in, "r_0": r0, "z_u0": z0,
                "varphi_0": phi0, "velocity_mode": vel.astype(int)}

    def filters(self, dt: float) -> dict:
        p = self.p
        f = {"u_b": LowPass(*p.u_filter, dt=dt), "r": LowPass(*p.r_filter, dt=dt),
             "z_u": LowPass(*p.z_filter, dt=dt), "varphi": LowPass(*p.varphi_filter, dt=dt)}
        f["u_b"].reset(0.0)
        f["r"].reset(p.r_hover)
        f["z_u"].reset(p.z_u_hover)
        f["varphi"].reset(0.0)
        return f

    def run(self, ts, substeps: int = 10, z_b=None) -> dict:
        """Smoothed references and derivatives on a uniform grid ``ts`` (starting at rest).

        The filters run at dt = (ts[1]-ts[0])/substeps (default: 500 Hz for a 50 Hz grid, the
        authors' step); the raw input over [tau, tau+dt) is raw(tau).  Returns arrays
        ``<name>_ref, <name>_dot, <name>_ddot`` for name in u_b, r, z_u, varphi (rad), plus
        varphi_ref_deg, psi_u_ref (= varphi_ref, eq. (47)), velocity_mode, the raw setpoints and,
        if ``z_b`` (scalar or array on ts, paper frame) is given, alpha_ref (eq. (46)).
        No Python loop over the substeps: the setpoints are evaluated on all of them at once and
        each filter is advanced by ``LowPass.states`` (its exact step, grouped per interval).
        """
        ts = np.asarray(ts, float)
        N = len(ts)
        if N > 1:
            h = np.diff(ts)
            if not np.allclose(h, h[0], rtol=1e-6, atol=1e-9):
                raise ValueError("ts must be uniformly spaced")
            dt = h[0] / substeps
        else:
            dt = 0.002
        fl = self.filters(dt)
        keys = {"u_b": "u_b0_filter_input", "r": "r_0", "z_u": "z_u0", "varphi": "varphi_0"}
        # the substeps: from 0 to ts[0] (filters at rest), then `substeps` per interval of ts
        n0 = int(round(ts[0] / dt)) if ts[0] > 0 else 0
        tau = np.concatenate([np.arange(n0) * dt, (ts[:-1, None] + np.arange(substeps) * dt).ravel()])
        held, at = self.raw_at(tau), self.raw_at(ts)
        out = {}
        for name, raw in keys.items():
            f = fl[name]
            f.x = f.states(held[raw][:n0])[:, -1]
            y = f.rates(f.states(held[raw][n0:], substeps), at[raw])
            out.update({f"{name}_{s}": v for s, v in zip(("ref", "dot", "ddot"), y)})
        out.update({key: at[key] for key in ("u_b0", "u_b0_filter_input", "r_0", "z_u0", "varphi_0", "velocity_mode")})
        out["varphi_ref_deg"] = np.degrees(out["varphi_ref"])
        out["psi_u_ref"] = out["varphi_ref"].copy()
        if z_b is not None:
            s = np.vstack(np.broadcast_arrays(out["z_u_ref"], z_b, out["r_ref"]))
            out["alpha_ref"] = np.asarray(alpha_bar().map(N)(s, 0.0, 0.0))[0]     # (46)
        out["t"] = ts
        return out


class C1Schedule(Schedule):
    """The scenario-C1 schedule (Sec. 4.2) as read off the authors' reference run."""

    def __init__(self):
        super().__init__(ScheduleC1Params())
