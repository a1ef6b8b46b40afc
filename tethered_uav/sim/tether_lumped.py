"""Integrating the lumped-mass tether (issue 26): the line alone between driven ends, and the bodies
with the line (``step_lumped``), both by fixed-step RK4 inside CasADi.

The line is stiff: its highest axial mode, adjacent nodes in opposition, has omega_max =
2 sqrt(EA / (m_s L_s)) and the damping ratio zeta = BA / (L_s sqrt(EA w)) (``Line.omega_max``,
``Line.zeta_max``), which bound the explicit RK4 step (``Line.rk4_step_limit``: 2 sqrt(2) / omega_max
undamped). The Dyneema line, 7 m in 10 segments: 18 400 rad/s, zeta 0.44, h < 0.14 ms, so 20 RK4 steps
in a 2 ms plant step (``substeps``); in 20 segments 37, in 40 (overdamped, zeta 1.8) 245. The power tether
in 10 segments: 7 000 rad/s, 8 steps.
"""
from __future__ import annotations

import math

import casadi as ca
import numpy as np

from ..model.tether_lumped import Line

# fraction of the RK4 stability limit a step may use (the damped highest mode lies inside the region)
STEP_FRACTION = 0.7
CHUNK = 500      # RK4 steps per call of the compiled rollout


def substeps(line: Line, dt: float) -> int:
    """RK4 steps of the line per plant step dt: the fewest with h <= STEP_FRACTION * rk4_step_limit."""
    return max(1, math.ceil(dt / (STEP_FRACTION * line.rk4_step_limit)))


def line_state(nodes: np.ndarray, node_vel: np.ndarray | None = None) -> np.ndarray:
    """y = [nodes, node_vel], each 3 x (n - 1) flattened column by column."""
    nodes = np.asarray(nodes, float)
    vel = np.zeros_like(nodes) if node_vel is None else np.asarray(node_vel, float)
    return np.concatenate([nodes.ravel(order="F"), vel.ravel(order="F")])


def split_state(y: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """(nodes, node_vel) of y, each 3 x (n - 1)."""
    m = 3 * (n - 1)
    return (np.reshape(y[:m], (3, n - 1), order="F"), np.reshape(y[m:], (3, n - 1), order="F"))


def line_step(line: Line) -> ca.Function:
    """One RK4 step of the line alone: (y, ends, line, p, t, env, h, relax) -> y_next, where ends is
    12 x 3, a column [end_a, end_a_vel, end_b, end_b_vel] at t, t + h/2 and t + h. ``relax`` (1/s) adds
    -relax * v to every node's acceleration: dynamic relaxation towards a static shape, a numerical
    device (0 is the line's own physics). Calls the compiled ``line_rhs_N{n}``."""
    rhs = line.rhs
    m = 3 * (line.n - 1)
    y, ends, h, t, relax = ca.MX.sym("y", 2 * m), ca.MX.sym("ends", 12, 3), ca.MX.sym("h"), ca.MX.sym("t"), ca.MX.sym("relax")
    lp, p, env = ca.MX.sym("line", rhs.size1_in(6)), ca.MX.sym("p", rhs.size1_in(7)), ca.MX.sym("env", rhs.size1_in(9))

    def ode(yy, k, tt):
        X, V = ca.reshape(yy[:m], 3, line.n - 1), ca.reshape(yy[m:], 3, line.n - 1)
        e = ends[:, k]
        acc = rhs(X, V, e[0:3], e[3:6], e[6:9], e[9:12], lp, p, tt, env)[0]
        return ca.vertcat(yy[m:], ca.reshape(acc, m, 1) - relax * yy[m:])

    k1 = ode(y, 0, t)
    k2 = ode(y + h / 2 * k1, 1, t + h / 2)
    k3 = ode(y + h / 2 * k2, 1, t + h / 2)
    k4 = ode(y + h * k3, 2, t + h)
    return ca.Function("line_step", [y, ends, lp, p, t, env, h, relax], [y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)],
                       ["y", "ends", "line", "p", "t", "env", "h", "relax"], ["y_next"])


def held(end_a: np.ndarray, end_b: np.ndarray) -> ca.Function:
    """Ends held still at end_a and end_b: t -> (end_a, end_a_vel, end_b, end_b_vel)."""
    t, z = ca.MX.sym("t"), ca.DM.zeros(3)
    return ca.Function("held", [t], [ca.DM(end_a), z, ca.DM(end_b), z])


def rollout(line: Line, y0: np.ndarray, h: float, n_steps: int, p: np.ndarray, env: np.ndarray,
            ends: ca.Function, t0: float = 0.0, relax: float = 0.0) -> np.ndarray:
    """n_steps RK4 steps of h of the line alone from y0 at t0, its ends driven by ``ends`` (a CasADi
    function t -> (end_a, end_a_vel, end_b, end_b_vel), e.g. ``held``). Returns the states after every
    step, shape (len(y0), n_steps). The steps run inside CasADi (``mapaccum``) with every input but the
    state built in as a constant, in chunks of CHUNK."""
    step = line_step(line)
    yt = ca.MX.sym("yt", len(y0) + 1)
    y, t = yt[:-1], yt[-1]
    e = ca.horzcat(*[ca.vertcat(*ends(t + c * h)) for c in (0.0, 0.5, 1.0)])
    y1 = step(y, e, line.vector, p, t, env, h, relax)
    one = ca.Function("one", [yt], [ca.vertcat(y1, t + h)])
    out, z = np.zeros((len(y0), n_steps)), np.concatenate([np.asarray(y0, float), [t0]])
    for k0 in range(0, n_steps, CHUNK):
        k = min(CHUNK, n_steps - k0)
        zs = np.asarray(one.mapaccum(k)(z))
        out[:, k0:k0 + k] = zs[:-1]
        z = zs[:, -1]
    return out


def step_lumped(line: Line, dt: float, n_sub: int) -> ca.Function:
    """One plant step dt of the bodies and the line together: n_sub generated RK4 steps
    ``step_lumped_N{n}`` (compiled) of dt / n_sub, with the motor lag and the thrust saturation of
    ``step_slack`` and the line's end forces on the hinges as generalized forces.
    (z, y, u_c, line, p, t, env, act) -> (z_next, y_next); z = [x, u_a] on the slack state layout."""
    name = f"step_lumped_N{line.n}"
    if name not in line.manifest["step_lumped"]:
        raise KeyError(f"{name} was not generated; step_lumped exists for {line.manifest['step_lumped']}")
    step = line.functions[name]
    z, y, u = ca.MX.sym("z", step.size1_in(0)), ca.MX.sym("y", step.size1_in(1)), ca.MX.sym("u_c", 4)
    lp, p, t, env, act = (ca.MX.sym(n, step.size1_in(i)) for n, i in (("line", 3), ("p", 4), ("t", 5), ("env", 6),
                                                                         ("act", 8)))
    h = dt / n_sub
    zk, yk = z, y
    for k in range(n_sub):
        zk, yk = step(zk, yk, u, lp, p, t + k * h, env, h, act)
    return ca.Function("plant_step_lumped", [z, y, u, lp, p, t, env, act], [zk, yk],
                       ["z", "y", "u_c", "line", "p", "t", "env", "act"], ["z_next", "y_next"])
