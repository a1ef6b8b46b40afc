"""The closed loop written the way a typical Python user would: ``sympy.lambdify`` + ``solve_ivp``.

The plant's right-hand sides come from the same SymPy derivation as the generated C
(``derivation.terms.reduced_residual``): the runtime model's residual is linear in its unknowns
(the accelerations, and the tension T when taut), so its coefficient matrix A (the reduced mass
matrix, plus the T column when taut) and b = -residual(unknowns = 0) are lambdified with
``sympy.lambdify(modules="numpy", cse=True)`` and ``np.linalg.solve(A, b)`` is called per
evaluation. The motor lag of Section 4.1 (u_a_dot = (sat(u_c) - u_a) / tau_m, thrust saturated to
[0, u1_max]) is appended to the state, as the generated ``step_*`` functions do.

Every 20 ms control period the same ``DSVCS`` object as ``scenarios.simulate`` gives u_c, held
over the period, and ``scipy.integrate.solve_ivp`` integrates the period in the current mode:

* taut: the 18-state taut model (r = l) with a terminal event at T = 0 (falling): the tether
  goes slack there (r = l, r_dot = 0) and the rest of the period is integrated slack;
* slack: the 20-state slack model with a terminal event at r = l (rising): the plastic impact of
  ``derivation.generate.plant_functions`` (v+ = v - M^-1 e (e.v) / (e.M^-1 e), e the r direction,
  M from the lambdified slack A) makes it taut and the rest of the period is integrated taut.

A taut period that starts with T < 0 goes slack at once (as ``Plant._advance``). No validity
checks (32) are made; the run is compared with the compiled one instead.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np


@dataclass
class Lambdified:
    """(A, b) of one runtime model as a numpy function, and how long SymPy took."""
    f: object
    names: tuple[str, ...]
    t_build: float
    t_lambdify: float


@dataclass
class LinearSystem:
    """A z = b of one runtime model, z the accelerations (and T when taut), as SymPy matrices."""
    A: object
    b: object
    args: list                     # [x, u, p, t, env]: x and the vectors as lists of symbols
    names: tuple[str, ...]
    t_build: float                 # reduced_residual
    t_split: float                 # A and b from the residual


_SYSTEMS: dict[tuple[bool, str], LinearSystem] = {}
_CACHE: dict[tuple[bool, str], Lambdified] = {}


def linear_system(slack: bool, coupling: str = "full") -> LinearSystem:
    """A = d(residual)/d(unknowns), b = -residual(unknowns = 0) of ``reduced_residual(slack, coupling)``
    (the residual is linear in its unknowns); cached per process."""
    key = (slack, coupling)
    if key in _SYSTEMS:
        return _SYSTEMS[key]
    from derivation import symbols as S
    from derivation.terms import reduced_residual

    t0 = time.perf_counter()
    R, names, unknowns = reduced_residual(slack, coupling)
    t_build = time.perf_counter() - t0
    t0 = time.perf_counter()
    by = {s.name: s for s in (*S.q, *S.qd, S.r, S.r_d)}
    xs = [by[n] for n in names] + [by[n + "_d"] for n in names]
    A = _coefficients(R, unknowns)
    b = -R.xreplace({s: 0 for s in unknowns})
    args = [xs, [S.u1, S.u2, S.u3, S.u4], list(S.p), S.t, list(S.ENV)]
    _SYSTEMS[key] = LinearSystem(A, b, args, tuple(names), t_build, time.perf_counter() - t0)
    return _SYSTEMS[key]


def _coefficients(R, unknowns: list):
    """``R.jacobian(unknowns)``, proved free of the unknowns (R linear in them). Every function and power
    free of the unknowns is held as a symbol while SymPy differentiates: its derivative is zero, and SymPy's
    test for that (the subtree's free symbols, recomputed at every node) was most of the Jacobian's time,
    on the Reynolds-number Min/Max and the Piecewise."""
    import sympy as sp
    u = set(unknowns)
    has: dict = {}                 # subexpression -> whether it holds an unknown (each shared one visited once)

    def visit(e) -> bool:
        if e not in has:
            has[e] = e in u if not e.args else any([visit(a) for a in e.args])
        return has[e]
    for e in R:
        visit(e)
    held = {a: sp.Dummy() for a, h in has.items() if not h and isinstance(a, (sp.Function, sp.Pow))}
    A = R.xreplace(held).jacobian(unknowns)
    if A.free_symbols & u:      # exact: what is held has no unknowns, so A has none iff R is linear in them
        raise ValueError("the residual is not linear in its unknowns")
    return A.xreplace({d: a for a, d in held.items()})


def lambdified(slack: bool, coupling: str = "full") -> Lambdified:
    """``lam(x, u, p, t, env) -> (A, b)`` of ``linear_system(slack, coupling)`` (cached per process)."""
    key = (slack, coupling)
    if key in _CACHE:
        return _CACHE[key]
    import sympy as sp

    sys_ = linear_system(slack, coupling)
    t0 = time.perf_counter()
    # use_imps=False: no implemented_function in the model, and looking for them walks the whole
    # expression tree (7 of its 12 s)
    lam = sp.lambdify(sys_.args, [sys_.A, sys_.b], modules="numpy", cse=True, use_imps=False)
    _CACHE[key] = Lambdified(lam, sys_.names, sys_.t_build, sys_.t_split + time.perf_counter() - t0)
    return _CACHE[key]


@dataclass
class BaselineRun:
    t: list[float] = field(default_factory=list)
    x: list[np.ndarray] = field(default_factory=list)     # slack layout, at every control instant
    switches: list[tuple[float, str]] = field(default_factory=list)
    nfev: int = 0
    ivp_calls: int = 0


class Baseline:
    """The hybrid plant of ``tethered_uav.plant.Plant`` as lambdified SymPy + ``solve_ivp``."""

    def __init__(self, plant, coupling: str, method: str = "RK45", rtol: float = 1e-6, atol: float = 1e-8):
        self.taut_m, self.slack_m = lambdified(False, coupling), lambdified(True, coupling)
        self.plant, self.method, self.rtol, self.atol = plant, method, rtol, atol
        n = plant.n                                          # 10 slack coordinates
        self.n = n
        self.ir, self.ird = n - 1, 2 * n - 1
        self.keep = np.array([i for i in range(2 * n) if i not in (self.ir, self.ird)])   # taut layout
        self.l = plant.params["l"]
        self.p, self.env = plant.p, plant.env_at(0.0)
        if plant.env.gust is not None:
            raise NotImplementedError("the baseline takes no gust(t)")
        self.tau_m, self.u1_max = plant.act
        assert list(self.slack_m.names) == plant.names[:n], (self.slack_m.names, plant.names)
        self.nfev = 0

    # ---- right-hand sides
    def _lag(self, u_a, u_c):
        sat = np.array([min(max(u_c[0], 0.0), self.u1_max), u_c[1], u_c[2], u_c[3]])
        return (sat - u_a) / self.tau_m

    def taut_eval(self, t, y):
        """(xdot of the 18 taut states, T) for y = [x_taut, u_a]."""
        self.nfev += 1
        A, b = self.taut_m.f(y[:18], y[18:], self.p, t, self.env)
        z = np.linalg.solve(A, np.ravel(b))
        return np.concatenate((y[9:18], z[:9])), z[9]

    def taut_rhs(self, t, y, u_c):
        xd, _ = self.taut_eval(t, y)
        return np.concatenate((xd, self._lag(y[18:], u_c)))

    def slack_rhs(self, t, y, u_c):
        self.nfev += 1
        A, b = self.slack_m.f(y[:20], y[20:], self.p, t, self.env)
        qdd = np.linalg.solve(A, np.ravel(b))
        return np.concatenate((y[10:20], qdd, self._lag(y[20:], u_c)))

    def impact(self, z, t):
        """The plastic impact at r = l (the generated ``impact``, from the lambdified slack M)."""
        n = self.n
        A, _ = self.slack_m.f(z[:2 * n], z[2 * n:], self.p, t, self.env)
        e = np.zeros(n)
        e[n - 1] = 1.0
        v = z[n:2 * n]
        Mie = np.linalg.solve(A, e)
        z = z.copy()
        z[n:2 * n] = v - Mie * (e @ v) / (e @ Mie)
        z[self.ir], z[self.ird] = self.l, 0.0
        return z

    # ---- one control period
    def _ivp(self, fun, t0, t1, y, u_c, event):
        from scipy.integrate import solve_ivp
        event.terminal = True
        sol = solve_ivp(fun, (t0, t1), y, method=self.method, rtol=self.rtol, atol=self.atol, args=(u_c,),
                        events=event)
        if sol.status < 0:
            raise RuntimeError(f"solve_ivp failed at t = {t0:.3f} s: {sol.message}")
        self.ivp_calls += 1
        return sol.t[-1], sol.y[:, -1], sol.status == 1

    def period(self, t0, t1, z, taut, u_c, switches):
        """Integrate z = [x (slack layout), u_a] over [t0, t1] with u_c held; returns (z, taut)."""
        t, guard = t0, 0
        while t < t1 - 1e-12:
            guard += 1
            if guard > 50:
                raise RuntimeError(f"baseline: more than 50 mode switches within the period at t = {t0:.2f} s")
            if taut:
                y = np.concatenate((z[self.keep], z[20:]))
                if self.taut_eval(t, y)[1] < 0:
                    taut = False
                    switches.append((t, "taut->slack"))
                    continue

                def tension(tt, yy, u_c):
                    return self.taut_eval(tt, yy)[1]
                tension.direction = -1
                t, y, hit = self._ivp(self.taut_rhs, t, t1, y, u_c, tension)
                z = np.zeros(24)
                z[self.keep], z[20:] = y[:18], y[18:]
                z[self.ir] = self.l
                if hit:
                    taut = False
                    switches.append((t, "taut->slack"))
            else:
                def reach(tt, yy, u_c):
                    return yy[self.ir] - self.l
                reach.direction = 1
                t, z, hit = self._ivp(self.slack_rhs, t, t1, z, u_c, reach)
                if hit:
                    z = self.impact(z, t)
                    taut = True
                    switches.append((t, "slack->taut"))
        return z, taut

    def run(self, ctl, x0, u_a0, t_start: float, t_end: float, taut: bool | None = None) -> BaselineRun:
        """From z = [x0, u_a0] at t_start to t_end with ``ctl(t, x, taut)`` every ``ctl.dt``."""
        self.nfev, self.ivp_calls = 0, 0
        z = np.concatenate((np.asarray(x0, float), np.asarray(u_a0, float)))
        if taut is None:
            taut = bool(z[self.ir] >= self.l - 1e-9)
        if taut:
            z[self.ir], z[self.ird] = self.l, 0.0
        out = BaselineRun()
        k0 = int(round(t_start / ctl.dt))
        N = int(round((t_end - t_start) / ctl.dt))
        for k in range(N):
            t = (k0 + k) * ctl.dt
            u_c = np.asarray(ctl(t, z[:20], taut), float)
            out.t.append(t)
            out.x.append(z[:20].copy())
            z, taut = self.period(t, t + ctl.dt, z, taut, u_c, out.switches)
        out.t.append((k0 + N) * ctl.dt)
        out.x.append(z[:20].copy())
        out.nfev, out.ivp_calls = self.nfev, self.ivp_calls
        return out
