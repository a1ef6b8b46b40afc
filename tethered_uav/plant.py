"""The hybrid taut/slack plant: the generated model stepped at 500 Hz with motor lag.

Taut (30): the 11-DOF model with r = l; its tension T (the constraint force) is checked at
every step and the tether goes slack when T would turn negative. Slack: r free, T = 0; when r
reaches l moving outward, the crossing is located within the step and the plastic impact of
the generated ``impact`` function makes the tether taut. Every step also checks the model's
validity (32): a buoy lifted clear of the water, a UAV at or below the sea surface or a
non-finite state stops the run with its reason; what was computed is kept.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .dynamics import Model, Waves, load


@dataclass(frozen=True)
class Environment:
    """Water and air (Section 2.4): waves, the current U_1 at psi_1, wind U_wd plus a gust(t)."""
    waves: Waves = Waves()
    U_1: float = 0.0
    psi_1: float = 0.0
    wind: tuple[float, float] = (0.0, 0.0)
    gust: Callable[[float], tuple[float, float]] | None = None


@dataclass(frozen=True)
class Actuators:
    """Section 4.1: motor time constant and thrust limit (thrust-to-weight about 2.5)."""
    tau_m: float = 0.05
    u1_max: float = 120.0


@dataclass
class Result:
    """A run: samples at every control step, mode switches and how the run ended."""
    names: list[str]
    t: list[float] = field(default_factory=list)
    x: list[np.ndarray] = field(default_factory=list)
    u_a: list[np.ndarray] = field(default_factory=list)
    u_c: list[np.ndarray] = field(default_factory=list)
    T: list[float] = field(default_factory=list)
    taut: list[bool] = field(default_factory=list)
    aux: list[dict[str, np.ndarray]] = field(default_factory=list)
    switches: list[tuple[float, str]] = field(default_factory=list)
    status: str = "running"

    def state(self, name: str) -> np.ndarray:
        """The time series of one state by its name, e.g. ``"z_b"`` or ``"alpha_d"``."""
        return np.array([x[self.names.index(name)] for x in self.x])

    @property
    def no_hanging(self) -> np.ndarray:
        """(31) at every sample: T below the tension that would lift the buoy."""
        return np.array(self.T) < self.series("T_hang").ravel()

    def series(self, key: str) -> np.ndarray:
        """The time series of one reported quantity (``Upsilon_im``, ``r_u``, ``omega_e``, ...)."""
        return np.array([a[key] for a in self.aux])


Controller = Callable[[float, np.ndarray, bool], np.ndarray]


class Plant:
    """The plant with one parameter set and environment; ``run`` integrates it.

    ``coupling="paper"`` integrates the paper's reduced buoy coupling instead of the full
    Lagrangian model (``derivation.model.build``; MODEL.md)."""

    def __init__(self, params: dict[str, float] | None = None, env: Environment = Environment(),
                 actuators: Actuators = Actuators(), dt: float = 0.002, model: Model | None = None,
                 system: str = "table1", coupling: str = "full"):
        self.model = model or load()
        if coupling not in ("full", "paper"):
            raise ValueError(f"coupling must be 'full' or 'paper', not {coupling!r}")
        self.suffix = "" if coupling == "full" else "_paper"
        self.p = self.model.param_vector(params, system)
        self.params = dict(zip(self.model.manifest["params"], self.p.tolist()))
        self.env = env
        self.act = np.array([actuators.tau_m, actuators.u1_max])
        self.dt = dt
        self.names = list(self.model.manifest["state_slack"])
        self.n = len(self.names) // 2
        self._env0 = self.model.env_vector(env.waves, env.U_1, env.psi_1, env.wind)
        f = self.model.fast
        self._taut, self._slack = f["step_taut" + self.suffix], f["step_slack" + self.suffix]
        self._impact, self._aux, self._energy = f["impact"], f["aux"], f["energy"]

    def state(self, **values: float) -> np.ndarray:
        """A state vector from named entries; r defaults to the tether length l."""
        x = np.zeros(2 * self.n)
        x[self.names.index("r")] = self.params["l"]
        for k, v in values.items():
            if k not in self.names:
                raise KeyError(f"unknown state {k!r}; states are {self.names}")
            x[self.names.index(k)] = v
        return x

    def floating_z_b(self, x: np.ndarray, t: float = 0.0) -> float:
        """The buoy height at which it displaces its own mass of water (Archimedes), found by
        bisection on the generated immersed volume at the buoy's position in x."""
        target, iz = self.params["m_b"] / self.params["rho_w"], self.names.index("z_b")
        lo, hi = -self.params["h_b"], self.params["h_b"]
        y = np.array(x, float)
        for _ in range(60):
            y[iz] = 0.5 * (lo + hi)
            lo, hi = (y[iz], hi) if self.aux(y, t)["Upsilon_im"][0] > target else (lo, y[iz])
        return float(y[iz])

    def env_at(self, t: float) -> np.ndarray:
        env = self._env0
        if self.env.gust is not None:
            env = env.copy()
            env[-2:] += self.env.gust(t)
        return env

    def aux(self, x: np.ndarray, t: float) -> dict[str, np.ndarray]:
        out = self._aux(x, self.p, t, self.env_at(t))
        return {k: np.asarray(v).ravel() for k, v in zip(self.model["aux"].name_out(), out)}

    def energy(self, x: np.ndarray, t: float = 0.0) -> float:
        """K + U of the reduced model (exact in still water)."""
        K, U = self._energy(x, self.p, t, self.env_at(t))
        return float(K[0] + U[0])

    def rollout(self, x0: np.ndarray, u: np.ndarray, n_steps: int, taut: bool = True) -> np.ndarray:
        """n_steps fixed RK4 steps in one mode with constant command u, inside compiled code
        (``mapaccum``); the actuators start at u. Returns the states after each step."""
        import casadi as ca
        step = self.model[("step_taut" if taut else "step_slack") + self.suffix]
        zt = ca.MX.sym("zt", 2 * self.n + 5)
        z_next = step(zt[:-1], u, self.p, zt[-1], self._env0, self.dt, self.act)
        z_next = z_next[0] if isinstance(z_next, (list, tuple)) else z_next
        F = ca.Function("one", [zt], [ca.vertcat(z_next, zt[-1] + self.dt)]).mapaccum(n_steps)
        out = np.asarray(F(np.concatenate([x0, u, [0.0]])))
        return out[:2 * self.n].T

    def reference(self, x0: np.ndarray, u: np.ndarray, t_end: float, n_out: int, taut: bool = True,
                  tol: float = 1e-12) -> np.ndarray:
        """High-accuracy run in one mode with constant inputs u (CasADi CVODES, variable step).

        Used to verify the fixed-step RK4; returns the states at n_out equally spaced times
        after t = 0. The environment's gust is not applied.
        """
        import casadi as ca
        name = ("f_taut" if taut else "f_slack") + self.suffix
        f = ca.Function.load(str(self.model.dir / f"{name}.casadi"))   # CVODES needs its sparsity
        keep = [i for i, nme in enumerate(self.names) if not taut or nme not in ("r", "r_d")]
        x = ca.MX.sym("x", len(keep))
        t = ca.MX.sym("t")
        ode = f(x, u, self.p, t, self._env0)
        ode = ode[0] if isinstance(ode, (list, tuple)) else ode
        grid = np.linspace(0, t_end, n_out + 1)[1:]
        integ = ca.integrator("reference", "cvodes", {"x": x, "t": t, "ode": ode}, 0.0, grid,
                              {"abstol": tol, "reltol": tol, "max_num_steps": 1000000})
        xs = np.asarray(integ(x0=np.asarray(x0)[keep])["xf"]).T
        out = np.tile(np.asarray(x0, float), (n_out, 1))
        out[:, keep] = xs
        return out

    def _step(self, z, u_c, t, h, taut):
        env = self.env_at(t)
        if taut:
            z1, T = self._taut(z, u_c, self.p, t, env, h, self.act)
            return z1.ravel(), float(T[0])
        return self._slack(z, u_c, self.p, t, env, h, self.act)[0].ravel(), 0.0

    def invalid(self, x: np.ndarray, t: float) -> str | None:
        """Why the state x at t leaves the model's validity (non-finite, (32), UAV in the sea), or None."""
        if not np.all(np.isfinite(x)):
            return f"non-finite state at t = {t:.3f} s"
        a = self.aux(x, t)
        if a["Upsilon_im"][0] <= 0:
            return f"buoy lifted clear of the water at t = {t:.3f} s (immersed volume 0, constraint (32))"
        if a["r_u"][2] <= a["zeta_u"][0]:
            return f"UAV at or below the sea surface at t = {t:.3f} s (z_u = {a['r_u'][2]:.3f} m)"
        return None

    def run(self, x0: np.ndarray, controller: Controller, t_end: float, control_dt: float = 0.02,
            u_a0: np.ndarray | None = None, progress: Callable[[float], None] | None = None) -> Result:
        """Integrate from x0 to t_end; ``controller(t, x, taut)`` gives u_c every control_dt;
        ``progress(t)``, if given, is called once per control step."""
        l, n, ir, ird = self.params["l"], self.n, self.names.index("r"), self.names.index("r_d")
        z = np.concatenate([np.asarray(x0, float), np.zeros(4) if u_a0 is None else u_a0])
        taut = bool(z[ir] >= l - 1e-9)
        if taut:
            z[ir], z[ird] = l, 0.0
        res = Result(self.names)
        n_sub = max(1, int(round(control_dt / self.dt)))
        t, T = 0.0, 0.0
        k = 0
        while t < t_end - 1e-12:
            u_c = np.asarray(controller(t, z[:2 * n], taut), float)
            if progress:
                progress(t)
            self._record(res, t, z, u_c, T, taut)
            for _ in range(n_sub):
                z, T, taut = self._advance(z, u_c, t, taut, res)
                k += 1
                t = k * self.dt
                reason = self.invalid(z[:2 * n], t)
                if reason:
                    res.status = reason
                    self._record(res, t, z, u_c, T, taut)
                    return res
        self._record(res, t, z, u_c, T, taut)
        res.status = "completed"
        return res

    def _advance(self, z, u_c, t, taut, res):
        """One step of dt with the mode switches of (30)."""
        l, ir, ird, h = self.params["l"], self.names.index("r"), self.names.index("r_d"), self.dt
        if taut:
            z1, T = self._step(z, u_c, t, h, True)
            if T >= 0:
                return z1, T, True
            res.switches.append((t, "taut->slack"))
        z1, _ = self._step(z, u_c, t, h, False)
        if z1[ir] < l:
            return z1, 0.0, False
        # the tether snaps taut within this step: locate the crossing, impact, finish taut
        s = min(max((l - z[ir]) / (z1[ir] - z[ir]), 0.0), 1.0) if z1[ir] != z[ir] else 0.0
        zc, _ = self._step(z, u_c, t, s * h, False) if s > 0 else (z.copy(), 0.0)
        zc[ir] = l
        x_plus = self._impact(zc[:2 * self.n], self.p, t + s * h, self.env_at(t + s * h))[0]
        zc[:2 * self.n] = np.asarray(x_plus).ravel()
        zc[ird] = 0.0
        res.switches.append((t + s * h, "slack->taut"))
        if s < 1:
            zc, T = self._step(zc, u_c, t + s * h, (1 - s) * h, True)
            return zc, T, True
        return zc, 0.0, True

    def _record(self, res, t, z, u_c, T, taut):
        n = 2 * self.n
        res.t.append(t)
        res.x.append(z[:n].copy())
        res.u_a.append(z[n:].copy())
        res.u_c.append(np.asarray(u_c, float).copy())
        res.T.append(T)
        res.taut.append(taut)
        res.aux.append(self.aux(z[:n], t))
