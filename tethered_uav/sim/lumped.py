"""The lumped-mass tether as the plant (issue 26, ``[tether] model = "lumped"``): the bodies of the slack
model with the line's end forces as generalized forces (``f_slack_lumped``), no taut/slack switch.

One plant step of dt (2 ms) is ``k_body`` multirate steps of h = dt / k_body, from the generated
``line_substep_N{N}`` and ``body_step_lumped[_paper]_N{N}`` (MODEL.md, "Lumped-mass tether", "The
lumped plant"):

1. the hinges (``hinges``), their velocities and accelerations at the step's start (``hinge_paths``);
2. the line alone over the step in n_sub / k_body semi-implicit (symplectic) Euler steps of dt / n_sub
   (``substeps``, an even number per body step; one evaluation of the line per step, where RK4 takes four
   for a limit only 2.2 times larger), its ends moving on the parabolas of those positions, velocities and
   accelerations (each Euler step from its start's position at its start's velocity); with
   ``tether.integrator = "implicit"``, IMPLICIT_STEPS backward Euler steps per body step instead
   (``line_substep_implicit``, solved by Newton: stable at any step, for a stiff or heavily damped line);
3. the bodies and the motor lag in one RK4 step of h, each stage's end forces from the stage's own
   hinges and the line's interior nodes at the step's start, middle and end.

Against given interior nodes a body of mass m feels one segment's stiffness and damping, at the rate
end_rate(m) (sqrt(EA / (L_s m)) while underdamped: the UAV on the Dyneema line in 10 segments, 267 rad/s);
k_body keeps end_rate(m_u) h at most BODY_FRACTION (``body_steps``: 2 for the Dyneema line, 3 with four
times its EA). The line's own highest mode sets the
semi-implicit n_sub (``Line.euler_step_limit``). ``period`` chains the plant steps of one control
period with ``hybrid.after_step`` (the hull's wetting, the slam on entry with the tether slack, the
validity codes), as ``hybrid.period`` does for the rigid tether.
The tether counts as taut while it pulls on the UAV with more than the whole line's weight w L g (more
than it can hang from the UAV) and its hinges are within CHORD of L apart (the results' ``coupled`` and
the controller's taut input). The chord alone, the hinges L apart, fails for a stiff line, whose sag
under tension shortens the chord more than the tension stretches it; the tension alone counts a line
settling after its start.
"""
from __future__ import annotations

import math

import casadi as ca
import numpy as np

from ..errors import ConfigError
from ..model.compiled import FastFunction, compile_function
from ..model.tether_lumped import Line, from_values
from . import hybrid
from .plant import Plant
from .tether_lumped import line_state

STEP_FRACTION = 0.8      # of the semi-implicit Euler limit a line step may use (its bound is sharp for the linear mode)
CHORD = 0.01            # the share of L by which the hinges' distance may fall short of L on a taut line
BODY_FRACTION = 0.5      # end_rate(m_u) h of a body step: the multirate step within 1 % of the coupled RK4 (tests)
MAX_SUBSTEPS = 1000      # line steps per plant step: beyond, a run is slower than real time
MAX_BODY_STEPS = 20      # body steps per plant step (EA 4e7 N on 10 segments with the 5 kg UAV)
STEPPED_REFUSAL = "tether.model = 'lumped' runs in the compiled closed loop only (not --stepped)"
# the line's step (tether.integrator): the generated function, and the line steps per body step for "implicit"
INTEGRATORS = ("semi_implicit", "implicit")
LINE_STEP = {"semi_implicit": "line_substep", "implicit": "line_substep_implicit"}
IMPLICIT_STEPS = 4       # per body step (even: the body RK4 reads the line at the middle and the end); tests
RELAX_TIME, RELAX_RATE, RELAX_CHUNK = 4.0, 5.0, 1000   # s, 1/s, steps per call: the line's start (``start``)


def body_steps(line: Line, mass: float, dt: float) -> int:
    """The bodies' RK4 steps per plant step dt: the fewest with end_rate(mass) h <= BODY_FRACTION."""
    return max(1, math.ceil(line.end_rate(mass) * dt / BODY_FRACTION))


def substeps(line: Line, dt: float, k: int = 1, integrator: str = "semi_implicit") -> int:
    """The line's steps per plant step dt, in k body steps: semi-implicit, the fewest with h <= STEP_FRACTION *
    euler_step_limit and an even number per body step; implicit (stable at any h), IMPLICIT_STEPS per body step."""
    if integrator == "implicit":
        return IMPLICIT_STEPS * k
    return 2 * k * max(1, math.ceil(dt / (STEP_FRACTION * line.euler_step_limit) / (2 * k)))


class LumpedPlant(Plant):
    """``Plant`` with the lumped-mass line of the resolved [tether] table ``spec`` (``scenarios.tether``),
    its length the plant's l; it runs in the compiled closed loop (``closed_loop``) only."""

    def __init__(self, spec: dict, *args, **kwargs):
        super().__init__(*args, **kwargs)
        if self.hydro != "table1":
            raise ValueError("a lumped-mass line takes hydro 'table1' (its generated body step has no radiation memory)")
        self.spec = spec
        self.line = Line(from_values(spec["line"], spec), length=self.params["l"], n=spec["N"])
        self.integrator = spec.get("integrator", INTEGRATORS[0])
        if self.integrator not in INTEGRATORS:
            raise ConfigError(f"tether: integrator {self.integrator!r} is unknown (known: {', '.join(INTEGRATORS)})")
        # the implicit step (21 000 instructions) at -O1: C2's closed loop compiles in 7 s instead of 15 s and runs 6 %
        # slower, the start's relaxation in 4 s instead of 10 s (0.5 s slower)
        self.rollout_default = "-O1" if self.integrator == "implicit" else "-O3"
        self.k_body = body_steps(self.line, self.params["m_u"], self.dt)
        self.n_sub = substeps(self.line, self.dt, self.k_body, self.integrator)
        if self.k_body > MAX_BODY_STEPS:
            raise ConfigError(f"tether: EA = {spec['EA']:g} N in {spec['N']} segments is too stiff for the bodies' "
                              f"step: {self.k_body} RK4 steps per {self.dt:g} s plant step against one segment "
                              f"({self.line.end_rate(self.params['m_u']):.0f} 1/s with m_u); at most "
                              f"{MAX_BODY_STEPS}: lower EA, BA or N")
        if self.n_sub > MAX_SUBSTEPS:
            raise ConfigError(f"tether: EA = {spec['EA']:g} N with w = {spec['w']:g} kg/m in {spec['N']} segments needs "
                              f"{self.n_sub} steps of the line per {self.dt:g} s plant step (its highest mode, "
                              f"{self.line.omega_max:.0f} rad/s); at most {MAX_SUBSTEPS}: lower EA or N, raise w, "
                              "or take tether.integrator = 'implicit'")
        self.m = 3 * (spec["N"] - 1)

    def run(self, *args, **kwargs):
        raise ConfigError(STEPPED_REFUSAL)

    def start(self, x0: np.ndarray) -> np.ndarray:
        """The line's state at t = 0: its nodes hanging at rest between the hinges of x0 (straight on the
        chord, then RELAX_TIME s of the line alone with its ends held, its node velocities decaying at
        RELAX_RATE besides: dynamic relaxation, a numerical device). A ConfigError as ``check_start``'s."""
        H_b, H_u = self.check_start(x0)
        h = self.dt / self.n_sub
        n = int(round(RELAX_TIME / h / RELAX_CHUNK))
        f = FastFunction(compile_function(line_steps(self, RELAX_CHUNK, math.exp(-RELAX_RATE * h)), opt=self.rollout_opt))
        yt, ends, lp, p, env = f.inputs
        yt[...] = np.r_[line_state(self.line.straight(H_b, H_u)), 0.0]
        for buf, v in zip((ends, lp, p, env), (np.r_[H_b, 0, 0, 0, H_u, 0, 0, 0, 0], self.line.vector, self.p,
                                               self.env_at(0.0))):
            buf[...] = v[:, None]             # the same ends, line, p and env at every step
        for _ in range(n):
            f.eval()
            yt[...] = f.outputs[0][:, -1]
        return yt[:-1].copy()

    def check_start(self, x0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The hinges H_b, H_u of x0; a ConfigError if they are as far apart as the line is long or farther
        (checked before anything is compiled)."""
        H_b, _, H_u, _ = self.hinges(x0)
        chord = float(np.linalg.norm(H_u - H_b))
        if chord >= self.line.length:
            raise ConfigError(f"tether: the hinges start {chord:.3f} m apart, not closer than the line's length "
                              f"l = {self.line.length:g} m: it would start stretched; raise parameters.l")
        return H_b, H_u

    def hinges(self, x: np.ndarray, t: float = 0.0) -> tuple[np.ndarray, ...]:
        """The generated ``hinges`` at the slack state x: H_b, v_H_b, H_u, v_H_u."""
        f = self.line.functions["hinges"]
        return tuple(np.asarray(v).ravel() for v in f(x, self.p, t, self.env_at(t)))


def _specialized(plant: LumpedPlant, name: str, outputs: tuple[str, ...] | None = None) -> ca.Function:
    return plant.model.specialized(name, dict(plant.fixed), outputs)


def line_steps(plant: LumpedPlant, n: int, decay: float = 1.0) -> ca.Function:
    """(yt, ends, line, p, env) -> yts: n generated ``line_substep`` of dt / n_sub from yt = [y, t] (``mapaccum``:
    a column per step), the node velocities multiplied by ``decay`` after each (1: the line's own physics)."""
    m, h = plant.m, plant.dt / plant.n_sub
    sub = _specialized(plant, f"{LINE_STEP[plant.integrator]}_N{plant.line.n}")
    yt, ends = ca.SX.sym("yt", 2 * m + 1), ca.SX.sym("ends", 13)
    lp, p, env = ca.SX.sym("line", len(plant.line.vector)), ca.SX.sym("p", len(plant.p)), ca.SX.sym("env", len(plant.env_at(0.0)))
    y1 = sub(yt[:-1], yt[-1], ends, lp, p, env, h)
    if decay != 1.0:
        y1 = ca.vertcat(y1[:m], decay * y1[m:])
    one = ca.Function("line_one", [yt, ends, lp, p, env], [ca.vertcat(y1, yt[-1] + h)], {"cse": True})
    return one.mapaccum("line_steps", n)


def plant_step(plant: LumpedPlant) -> ca.Function:
    """(z, y, u_c, t, p, env, act, line) -> (z_next, y_next): one plant step, ``k_body`` multirate steps
    (module docstring)."""
    N, m, nx, k = plant.line.n, plant.m, 2 * plant.n, plant.k_body
    h, n = plant.dt / k, plant.n_sub // k                      # a body step and its line steps
    body = _specialized(plant, f"body_step_lumped{plant.suffix}_N{N}")
    half, paths = line_steps(plant, n // 2), hinge_paths(plant, n)
    z, y, u, t = ca.MX.sym("z", nx + 4), ca.MX.sym("y", 2 * m), ca.MX.sym("u_c", 4), ca.MX.sym("t")
    P, E, act, L = (ca.MX.sym(k, n) for k, n in (("p", len(plant.p)), ("env", len(plant.env_at(0.0))), ("act", 2),
                                                 ("line", len(plant.line.vector))))
    s = np.arange(n) * h / n                                    # the line steps' starts after a body step's
    zk, yk = z, y
    for j in range(k):
        tj = t + j * h
        ends = ca.vertcat(paths(zk, yk, L, P, tj, E, s), ca.DM(s).T + tj)
        y1 = half(ca.vertcat(yk, tj), ends[:, :n // 2], L, P, E)[:, -1]
        y2 = half(y1, ends[:, n // 2:], L, P, E)[:, -1]
        zk, yk = body(zk, yk, y1[:-1], y2[:-1], u, L, P, tj, E, h, act), y2[:-1]
    return ca.Function("lumped_step", [z, y, u, t, P, E, act, L], [zk, yk],
                       ["z", "y", "u_c", "t", "p", "env", "act", "line"], ["z_next", "y_next"])


def hinge_paths(plant: LumpedPlant, n: int) -> ca.Function:
    """(z, y, line, p, t, env, s) -> the hinges' positions and velocities [H_b, v_b, H_u, v_u] at the n times
    t + s (a column each) on the parabolas of their position, velocity and acceleration at t. The
    acceleration is the hinge velocity's derivative (CasADi's AD of the generated ``hinges``) along the
    bodies' rates at t, those of ``f_slack_lumped`` with the line's end forces at t."""
    N, m, nx = plant.line.n, plant.m, 2 * plant.n
    hinges = _specialized(plant, "hinges")
    rhs = _specialized(plant, f"line_rhs_N{N}", ("F_end_a", "F_end_b"))
    forces = _specialized(plant, "hinge_forces")
    f = _specialized(plant, "f_slack_lumped" + plant.suffix)
    z, y, t = ca.SX.sym("z", nx + 4), ca.SX.sym("y", 2 * m), ca.SX.sym("t")
    L, p, env = ca.SX.sym("line", len(plant.line.vector)), ca.SX.sym("p", len(plant.p)), ca.SX.sym("env", len(plant.env_at(0.0)))
    s = ca.SX.sym("s", 1, n)
    x = z[:nx]
    H_b, v_b, H_u, v_u = hinges(x, p, t, env)
    F_a, F_b = rhs(ca.reshape(y[:m], 3, N - 1), ca.reshape(y[m:], 3, N - 1), H_b, v_b, H_u, v_u, L, p, t, env)
    xdot = f(x, z[nx:], forces(x, F_a, F_b, p, t, env), p, t, env)
    v = ca.vertcat(v_b, v_u)
    a = ca.jtimes(v, x, xdot) + ca.jacobian(v, t)                  # d/dt of the hinge velocities
    H = ca.vertcat(H_b, H_u)
    pos, vel = H + v @ s + 0.5 * a @ (s * s), v + a @ s
    out = ca.vertcat(pos[0:3, :], vel[0:3, :], pos[3:6, :], vel[3:6, :])
    return ca.Function("hinge_paths", [z, y, L, p, t, env, s], [out], {"cse": True})


def line_outputs(plant: LumpedPlant) -> ca.Function:
    """(x, y, line, p, t, env) -> (T, T_b, stretch, chord, taut, H_b, H_u): the tension of the end segments at
    the UAV (T) and at the buoy (T_b), the line's stretch (its nodes' polyline over L, minus 1), the hinges'
    distance, whether the line is taut (module docstring), and the hinges."""
    N, m, nx = plant.line.n, plant.m, 2 * plant.n
    hinges = _specialized(plant, "hinges")
    rhs = _specialized(plant, f"line_rhs_N{N}", ("T_seg",))
    x, y, t = ca.MX.sym("x", nx), ca.MX.sym("y", 2 * m), ca.MX.sym("t")
    L, p, env = ca.MX.sym("line", len(plant.line.vector)), ca.MX.sym("p", len(plant.p)), ca.MX.sym("env", len(plant.env_at(0.0)))
    H_b, v_b, H_u, v_u = hinges(x, p, t, env)
    X, V = ca.reshape(y[:m], 3, N - 1), ca.reshape(y[m:], 3, N - 1)
    T = rhs(X, V, H_b, v_b, H_u, v_u, L, p, t, env)
    pts = ca.horzcat(H_b, X, H_u)
    length = sum(ca.norm_2(pts[:, k + 1] - pts[:, k]) for k in range(N))
    chord = ca.norm_2(H_u - H_b)
    names = plant.line.manifest["line_params"]
    l, w = L[names.index("L")], L[names.index("w")]
    weight = w * l * p[list(plant.params).index("g")]
    return ca.Function("line_outputs", [x, y, L, p, t, env], [T[N - 1], T[0], length / l - 1, chord,
                                                            ca.logic_and(T[N - 1] > weight, chord >= (1 - CHORD) * l),
                                                            H_b, H_u],
                       ["x", "y", "line", "p", "t", "env"], ["T", "T_b", "stretch", "chord", "taut", "H_b", "H_u"])


def polyline(ends: np.ndarray, nodes: np.ndarray) -> np.ndarray:
    """The line from the buoy's hinge through its nodes to the UAV's, shape (n, 3, N + 1), from rows of the
    hinges [H_b, H_u] (n, 6) and of the interior nodes (n, 3 (N - 1), column by column)."""
    n = len(ends)
    inner = nodes.reshape(n, -1, 3).transpose(0, 2, 1)
    return np.concatenate([ends[:, :3, None], inner, ends[:, 3:, None]], axis=2)


def period(plant: LumpedPlant, n: int) -> ca.Function:
    """n plant steps from substep index k0, each followed by ``hybrid.after_step`` (the tether slack for its
    slam), the plant frozen from the first violation on. (z, y, taut, wet, stop, t_stop, u_c, k0, p, envs, act,
    line) -> (z, y, taut, wet, T, stop, t_stop, events), events one ``hybrid.EVENTS`` column per substep (the
    taut flag's switches as the tether's)."""
    step, out = plant_step(plant), line_outputs(plant)
    after = hybrid.after_step(plant.model, plant.immersion, plant.strict, plant.fixed)
    nx, m, dt = 2 * plant.n, plant.m, plant.dt
    z0, y0, u_c = ca.MX.sym("z", nx + 4), ca.MX.sym("y", 2 * m), ca.MX.sym("u_c", 4)
    taut0, wet0, stop0, t_stop0, k0 = (ca.MX.sym(s) for s in ("taut", "wet", "stop", "t_stop", "k0"))
    p, act, L = ca.MX.sym("p", len(plant.p)), ca.MX.sym("act", 2), ca.MX.sym("line", len(plant.line.vector))
    envs = ca.MX.sym("envs", len(plant.env_at(0.0)), n)
    zp, yp, taut, wet, T, stop, t_stop, events = z0, y0, taut0, wet0, ca.MX(0.0), stop0, t_stop0, []
    for j in range(n):
        env = envs[:, j]
        pw = hybrid.with_wetting(plant.model, p, wet) if plant.immersion == "wetted" else p
        z1, y1 = step(zp, yp, u_c, (k0 + j) * dt, pw, env, act, L)
        t1 = (k0 + j + 1) * dt
        x1, wet1, exit_, entry, clear, code = after(z1[:nx], 0.0, wet, t1, p, env)
        T1, _, _, _, taut1, _, _ = out(x1, y1, L, p, t1, env)
        live = stop == 0
        to_slack, to_taut = live * taut * ca.logic_not(taut1), live * ca.logic_not(taut) * taut1
        zp, yp = ca.if_else(live, ca.vertcat(x1, z1[nx:]), zp), ca.if_else(live, y1, yp)
        T, taut, wet = ca.if_else(live, T1, T), ca.if_else(live, taut1, taut), ca.if_else(live, wet1, wet)
        stop, t_stop = ca.if_else(live, code, stop), ca.if_else(live, t1, t_stop)
        events.append(ca.vertcat(to_slack, to_taut, t1, live * exit_, live * entry, live * ca.logic_not(wet1), clear))
    return ca.Function("lumped_period", [z0, y0, taut0, wet0, stop0, t_stop0, u_c, k0, p, envs, act, L],
                       [zp, yp, taut, wet, T, stop, t_stop, ca.horzcat(*events)],
                       ["z", "y", "taut", "wet", "stop", "t_stop", "u_c", "k0", "p", "envs", "act", "line"],
                       ["z_next", "y_next", "taut_next", "wet_next", "T_next", "stop_next", "t_stop_next", "events"])
