"""The hybrid taut/slack plant: the generated model stepped at 500 Hz with motor lag.

Taut (30): the 11-DOF model with r = l; its tension T (the constraint force) is checked at
every step and the tether goes slack when T would turn negative. Slack: r free, T = 0; when r
reaches l moving outward, the crossing is located within the step and the plastic impact of
the generated ``impact`` function makes the tether taut (one definition: ``hybrid``). The hull's
exits from and entries into the water are followed and recorded (``Result.excursions``). A UAV at
or below the sea surface or a non-finite state stops the run with its reason, and so does a buoy
lifted clear of the water (32) if the plant is ``strict``; what was computed is kept.
"""
from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import lru_cache

import casadi as ca
import numpy as np

from ..control.base import Controller, command
from ..errors import ConfigError
from ..model import radiation_memory as memory
from ..model.compiled import FastFunction, compile_function
from ..model.environment import Actuators, Environment
from ..model.generated import Model, load
from ..model.parameters import parameters
from . import hybrid

ROLLOUT_OPT = "TETHERED_UAV_ROLLOUT_OPT"
LEVELS = ("-O0", "-O1", "-O2", "-O3", "-Os")


def rollout_level(default: str) -> str:
    """gcc's level for a compiled closed loop and a stepped plant's period: ``$TETHERED_UAV_ROLLOUT_OPT`` where it is
    set, else ``default``. C1's loop compiles in 2.2 s at -O3, 1.4 s at -O1 (13 % slower runs), 0.9 s at -O0 (twice as
    slow), to the same values within 1e-11; its period in 0.9 s at -O1, 0.5 s at -O0 (33 against 93 us a call).
    ``make test`` sets -O0: a suite of short runs pays for its compiles, not its rollouts; a test compares the two."""
    level = os.environ.get(ROLLOUT_OPT) or default
    if level not in LEVELS:
        raise ConfigError(f"${ROLLOUT_OPT} = {level!r} is not one of {', '.join(LEVELS)}")
    return level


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
    wet: list[bool] = field(default_factory=list)
    aux: list[dict[str, np.ndarray]] = field(default_factory=list)
    switches: list[tuple[float, str]] = field(default_factory=list)
    status: str = "running"
    excursions: dict = field(default_factory=dict)      # ``hybrid.excursions``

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


@lru_cache(maxsize=None)
def _compiled_period(args: tuple, opt: str) -> FastFunction:
    return FastFunction(compile_function(hybrid.period(*args), opt=opt))


@lru_cache(maxsize=None)
def _compiled_aux(model: Model) -> FastFunction:
    """The generated ``aux`` alone, compiled (-O1: under a second of gcc), for the records of a stepped run."""
    return FastFunction(compile_function(model.casadi("aux"), opt="-O1"))


class Plant:
    """The plant with one parameter set and environment; ``run`` integrates it.

    ``coupling="paper"`` integrates the paper's reduced buoy coupling instead of the full
    Lagrangian model (``derivation.model.build``; MODEL.md). ``immersion`` (``hybrid.IMMERSIONS``):
    ``"wetted"`` switches the hull's added mass, radiation damping and bottom friction off in the
    air, ``"authors"`` keeps them (their saturated immersion). ``strict`` stops a run when the buoy
    leaves the water (32). ``impact`` (``hybrid.IMPACTS``): the rule at the tether's snap, the plastic
    impact or the authors' restart (rates kept, r_dot dropped). ``hydro`` (``memory.HYDRO``): the
    radiation damping of (19) (``"table1"``, the parameters' a_ii, b_ii) or Cummins' memory fitted to the
    committed BEM table of ``system`` (``"bem"``: A(inf) as added mass, the memory's states appended to
    the plant's state z = [x, u_a, xi]). The BEM values (``hydro_params``) are built into the plant's
    functions; ``p`` and ``params`` stay the scenario's, which the controllers' models read."""

    rollout_default = "-O3"  # gcc's level for the plant's compiled closed loop (``closed_loop.compile_rollout``)

    @property
    def rollout_opt(self) -> str:
        """``rollout_default``, or ``$TETHERED_UAV_ROLLOUT_OPT`` where it is set (``rollout_level``)."""
        return rollout_level(self.rollout_default)

    def __init__(self, params: dict[str, float] | None = None, env: Environment = Environment(),
                 actuators: Actuators = Actuators(), dt: float = 0.002, model: Model | None = None,
                 system: str = "table1", coupling: str = "full", immersion: str = "wetted", strict: bool = False,
                 impact: str = "plastic", hydro: str = "table1"):
        self.model = model or load()
        if coupling not in ("full", "paper"):
            raise ValueError(f"coupling must be 'full' or 'paper', not {coupling!r}")
        if immersion not in hybrid.IMMERSIONS:
            raise ValueError(f"immersion must be one of {hybrid.IMMERSIONS}, not {immersion!r}")
        if hydro not in memory.HYDRO:
            raise ValueError(f"hydro must be one of {memory.HYDRO}, not {hydro!r}")
        self.suffix = "" if coupling == "full" else "_paper"
        self.hydro, self.hydro_params, self.rad, self.n_xi = hydro, {}, (), 0
        if hydro == "bem":
            spec = self.model.manifest["radiation"]
            table = memory.load(system)
            self.hydro_params = memory.overrides(table, system, parameters(system, params))
            self.rad = tuple(memory.pack(table, spec["order"]).tolist())
            self.n_xi = len(spec["modes"]) * spec["order"]
        if impact not in hybrid.IMPACTS:
            raise ValueError(f"impact must be one of {hybrid.IMPACTS}, not {impact!r}")
        self.immersion, self.strict, self.impact = immersion, strict, impact
        self.p = self.model.param_vector({**(params or {}), "wet": 1.0}, system)   # W: set per step by hybrid
        self.params = dict(zip(self.model.manifest["params"], self.p.tolist()))
        self.env = env
        self.act = np.array([actuators.tau_m, actuators.u1_max])
        self.dt = dt
        self.names = list(self.model.manifest["state_slack"])
        self.n = len(self.names) // 2
        self._env0 = self.model.env_vector(env.waves, env.U_1, env.psi_1, env.wind)
        # built into the step; with hydro "bem" also its added masses and radiation damping, so that p (which
        # the controllers read) keeps the scenario's
        self.fixed = hybrid.fixed_inputs(self.model, self.params, self._env0) + tuple(sorted(self.hydro_params.items()))
        self._p_hull = self.model.param_vector({**(params or {}), **self.hydro_params, "wet": 1.0}, system)
        # the generated aux and energy in CasADi's virtual machine: a run's setup calls them a few dozen times,
        # so a first run compiles no library for them (the plant group's C takes 9 s of gcc); the records of a
        # stepped run take the compiled aux (``_compiled_aux``)
        self._aux, self._energy = (FastFunction(self.model.casadi(k)) for k in ("aux", "energy"))
        self._validity: FastFunction | None = None

    @property
    def steps(self) -> str:
        """The suffix of the generated steps the plant integrates: the coupling's, and "_bem" with the
        radiation memory (``suffix`` alone names the coupling's model, which the controllers take)."""
        return self.suffix + ("_bem" if self.rad else "")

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

    def aux(self, x: np.ndarray, t: float, f: FastFunction | None = None) -> dict[str, np.ndarray]:
        """The generated ``aux`` outputs at x and t (by ``f``, the generated function or a compiled one)."""
        out = (f or self._aux)(x, self._p_hull, t, self.env_at(t))
        return {k: np.asarray(v).ravel() for k, v in zip(self._aux.function.name_out(), out)}

    def wet(self, x: np.ndarray, t: float = 0.0) -> bool:
        """Whether the hull is in the water (immersed volume > 0), the plant's wetting at a start."""
        return bool(self.aux(x, t)["Upsilon_im"][0] > 0)

    def energy(self, x: np.ndarray, t: float = 0.0, wet: bool = True) -> float:
        """K + U of the reduced model (exact in still water), K with the hull's wetting ``wet``."""
        p = self._p_hull.copy()
        p[list(self.params).index("wet")] = float(wet or self.immersion == "authors")
        K, U = self._energy(x, p, t, self.env_at(t))
        return float(K[0] + U[0])

    def rollout(self, x0: np.ndarray, u: np.ndarray, n_steps: int, taut: bool = True) -> np.ndarray:
        """n_steps fixed RK4 steps in one mode with constant command u, inside compiled code
        (``mapaccum``); the actuators start at u. Returns the states after each step."""
        import casadi as ca
        step = self.step("taut" if taut else "slack")
        zt = ca.MX.sym("zt", step.size1_in(0) + 1)
        z_next = step(zt[:-1], u, self.p, zt[-1], self._env0, self.dt, self.act)
        z_next = z_next[0] if isinstance(z_next, (list, tuple)) else z_next
        F = ca.Function("one", [zt], [ca.vertcat(z_next, zt[-1] + self.dt)]).mapaccum(n_steps)
        out = np.asarray(F(np.concatenate([x0, u, np.zeros(self.n_xi), [0.0]])))
        return out[:2 * self.n].T

    def step(self, mode: str):
        """The generated RK4 step of ``mode`` ("taut" or "slack") of this plant: (z, u_c, p, t, env, h, act)
        -> z_next (and T when taut), the radiation fits built in with hydro = "bem"."""
        if not self.rad:
            return self.model[f"step_{mode}{self.suffix}"]
        return self.model.specialized(f"step_{mode}{self.steps}", dict(self.hydro_params), bound={"rad": self.rad})

    def reference(self, x0: np.ndarray, u: np.ndarray, t_end: float, n_out: int, taut: bool = True,
                  tol: float = 1e-12) -> np.ndarray:
        """High-accuracy run in one mode with constant inputs u (CasADi CVODES, variable step).

        Used to verify the fixed-step RK4; returns the states at n_out equally spaced times
        after t = 0. The environment's gust is not applied.
        """
        import casadi as ca
        if self.rad:
            raise NotImplementedError("Plant.reference integrates (19)'s model; hydro 'bem' has no CVODES reference")
        name = ("f_taut" if taut else "f_slack") + self.suffix
        f = self.model.casadi(name)                         # CVODES needs its sparsity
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

    def invalid(self, x: np.ndarray, t: float) -> str | None:
        """Why the state x at t leaves the model's validity (``hybrid.validity``), or None."""
        if self._validity is None:
            self._validity = FastFunction(hybrid.validity(self.model, self.strict))
        code = int(self._validity(x, t, self.p, self.env_at(t))[0][0])
        return hybrid.reason(code, t, float(self.aux(x, t)["r_u"][2]) if code == hybrid.UAV_IN_SEA else 0.0)

    def period(self, n: int) -> FastFunction:
        """``hybrid.period`` of n substeps for this plant, compiled (cached per model, coupling, dt, n,
        immersion, strict and the inputs built in as constants, ``fixed``: switches, waves of amplitude 0) at gcc -O1
        (``rollout_level``): C1's in 0.9 s of CPU instead of 1.5 s at -O3 (E3's 1.5 s instead of 2.0 s), a call as
        fast (C1 26 / 24 us, E3 47 / 52 us at -O1 / -O3: a stepped run is bound by its Python)."""
        return _compiled_period(self._period_args(n), rollout_level("-O1"))

    def period_function(self, n: int) -> ca.Function:
        """``hybrid.period`` of n substeps for this plant, not compiled (what the closed loop builds in)."""
        return hybrid.period(*self._period_args(n))

    def _period_args(self, n: int) -> tuple:
        return (self.model, self.steps, self.dt, n, self.immersion, self.strict, self.fixed, self.impact, self.rad)

    def run(self, x0: np.ndarray, controller: Controller, t_end: float, control_dt: float = 0.02,
            u_a0: np.ndarray | None = None, progress: Callable[[float], None] | None = None) -> Result:
        """Integrate from x0 to t_end; ``controller(t, x, taut)`` gives u_c every control_dt, held over
        the period's plant steps (``hybrid.period``); ``progress(t)``, if given, is called once per
        control step."""
        l, nx, ir, ird = self.params["l"], 2 * self.n, self.names.index("r"), self.names.index("r_d")
        z = np.concatenate([np.asarray(x0, float), np.zeros(4) if u_a0 is None else u_a0, np.zeros(self.n_xi)])
        taut = bool(z[ir] >= l - 1e-9)
        if taut:
            z[ir], z[ird] = l, 0.0
        res, wet, log = Result(self.names), self.wet(z[:nx]), []
        n = hybrid.n_sub(control_dt, self.dt)
        f = self.period(n)
        z_in, taut_in, wet_in, T_in, stop_in, t_stop_in, u_in, k0_in, p_in, env_in, act_in = f.inputs
        z_out, taut_out, wet_out, T_out, stop_out, t_stop_out, events = f.outputs
        events = events.reshape(len(hybrid.EVENTS), n, order="F")
        p_in[:], act_in[:] = self.p, self.act
        env_in = env_in.reshape(len(self._env0), n, order="F")          # a view, also for n = 1
        env_in[:] = self._env0[:, None]
        T, u_c = 0.0, np.zeros(4)
        for k in range(hybrid.n_periods(t_end, n, self.dt)):
            t = k * n * self.dt
            u_c = command(controller, t, z[:nx], taut)
            if progress:
                progress(t)
            self._record(res, t, z, u_c, T, taut, wet)
            if self.env.gust is not None:
                for j in range(n):
                    env_in[:, j] = self.env_at((k * n + j) * self.dt)
            z_in[:], taut_in[0], wet_in[0], T_in[0], stop_in[0], t_stop_in[0], u_in[:], k0_in[0] = \
                z, taut, wet, T, 0, 0, u_c, k * n
            f.eval()
            z, taut, wet, T = z_out.copy(), bool(taut_out[0]), bool(wet_out[0]), float(T_out[0])
            log.append(events.copy())
            for j in range(n):
                if events[0, j]:
                    res.switches.append(((k * n + j) * self.dt, "taut->slack"))
                if events[1, j]:
                    res.switches.append((float(events[2, j]), "slack->taut"))
            if stop_out[0]:
                t_stop = float(t_stop_out[0])
                res.status = self.invalid(z[:nx], t_stop) or f"invalid state at t = {t_stop:.3f} s"
                self._record(res, t_stop, z, u_c, T, taut, wet)
                res.excursions = hybrid.excursions(np.hstack(log), self.dt)
                return res
        self._record(res, hybrid.n_periods(t_end, n, self.dt) * n * self.dt, z, u_c, T, taut, wet)
        res.status = "completed"
        res.excursions = hybrid.excursions(np.hstack(log) if log else np.zeros((len(hybrid.EVENTS), 0)), self.dt)
        return res

    def _record(self, res, t, z, u_c, T, taut, wet):
        n = 2 * self.n
        res.t.append(t)
        res.x.append(z[:n].copy())
        res.u_a.append(z[n:n + 4].copy())
        res.u_c.append(np.asarray(u_c, float).copy())
        res.T.append(T)
        res.taut.append(taut)
        res.wet.append(wet)
        res.aux.append(self.aux(z[:n], t, _compiled_aux(self.model)))
