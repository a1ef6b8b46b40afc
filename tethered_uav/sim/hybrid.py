"""The hybrid taut/slack step of the plant, defined once in CasADi.

``substep`` is one plant step of dt with the mode switches of (30): the taut step, the switch to
slack when its tension would turn negative, the slack step and, on r >= l, the crossing located
linearly within the step, the generated plastic ``impact`` and the rest of the step taut
(``Function.if_else``: only the branch taken is evaluated). ``validity`` codes the checks of the
model's validity after each step: a non-finite state, the buoy lifted clear of the water (32),
the UAV at or below the sea surface. ``period`` chains the substeps of one control period and
freezes the plant from the first violation on, so that the stop's state and time are kept.

The Python-stepped plant (``Plant.run``) and the compiled closed loop (``closed_loop``) both call
``period``; nothing of the step is written a second time.
"""
from __future__ import annotations

import casadi as ca

from ..model.generated import Model

VALID, NON_FINITE, LIFTED_CLEAR, UAV_IN_SEA = 0, 1, 2, 3
EVENTS = ("to_slack", "to_taut", "t_taut")      # rows of period's events, one column per substep


def n_sub(control_dt: float, dt: float) -> int:
    """Plant steps per control period."""
    return max(1, int(round(control_dt / dt)))


def n_periods(t_end: float, n: int, dt: float) -> int:
    """The number of control periods of n plant steps of dt that reach t_end."""
    k = 0
    while k * n * dt < t_end - 1e-12:
        k += 1
    return k


def substep(model: Model, suffix: str, dt: float) -> ca.Function:
    """(z, taut, u_c, t, p, env, act) -> (z_next, T, taut_next, to_slack, to_taut, t_taut); z is the
    state and the actuators."""
    names = list(model.manifest["state_slack"])
    nx, ir, ird, il = len(names), names.index("r"), names.index("r_d"), list(model.manifest["params"]).index("l")
    taut_f, slack_f = model.casadi("step_taut" + suffix), model.casadi("step_slack" + suffix)
    impact = model.casadi("impact")
    z, z1, u, t, T = (ca.MX.sym(n, k) for n, k in (("z", nx + 4), ("z1", nx + 4), ("u_c", 4), ("t", 1), ("T", 1)))
    p, env, act = (ca.MX.sym(n, taut_f.size1_in(i)) for n, i in (("p", 2), ("env", 4), ("act", 6)))
    l = p[il]

    def fn(name, args, out):
        return ca.Function(name, [*args, p, env, act], out)

    # the tether snaps taut within the step: crossing located linearly, impact, the rest taut
    dr = z1[ir] - z[ir]
    s = ca.if_else(dr != 0, ca.fmin(ca.fmax((l - z[ir]) / dr, 0.0), 1.0), 0.0)
    zc = ca.if_else(s > 0, slack_f(z, u, p, t, env, s * dt, act), z)
    zc[ir] = l
    tc = t + s * dt
    zc = ca.vertcat(impact(zc[:nx], p, tc, env), zc[nx:])
    zc[ird] = 0.0
    zt, Tt = taut_f(zc, u, p, tc, env, (1 - s) * dt, act)
    one, zero = ca.MX(1.0), ca.MX(0.0)
    snap = fn("snap", [z, z1, u, t], [ca.if_else(s < 1, zt, zc), ca.if_else(s < 1, Tt, 0.0), one, one, tc])
    free = fn("free", [z, z1, u, t], [z1, zero, zero, zero, zero])
    z1s = slack_f(z, u, p, t, env, dt, act)
    slack = fn("slack", [z, u, t], ca.Function.if_else("crossing", snap, free)(
        ca.logic_not(z1s[ir] < l), z, z1s, u, t, p, env, act))

    zn, Tn, taut_n, st, t_st = slack(z, u, t, p, env, act)
    from_slack = fn("from_slack", [z, u, t], [zn, Tn, taut_n, zero, st, t_st])
    keep = fn("keep", [z, z1, T, u, t], [z1, T, one, zero, zero, zero])
    goes_slack = fn("goes_slack", [z, z1, T, u, t], [zn, Tn, taut_n, one, st, t_st])
    z1t, T1t = taut_f(z, u, p, t, env, dt, act)
    from_taut = fn("from_taut", [z, u, t], ca.Function.if_else("holds", keep, goes_slack)(
        T1t >= 0, z, z1t, T1t, u, t, p, env, act))
    taut = ca.MX.sym("taut")
    out = ca.Function.if_else("mode", from_taut, from_slack)(taut, z, u, t, p, env, act)
    return ca.Function("substep", [z, taut, u, t, p, env, act], out, ["z", "taut", "u_c", "t", "p", "env", "act"],
                       ["z_next", "T", "taut_next", "to_slack", "to_taut", "t_taut"])


def validity(model: Model) -> ca.Function:
    """(x, t, p, env) -> code: VALID, NON_FINITE, LIFTED_CLEAR (immersed volume 0, (32)) or UAV_IN_SEA."""
    aux = model.casadi("aux")
    x, t = ca.MX.sym("x", aux.size1_in(0)), ca.MX.sym("t")
    p, env = ca.MX.sym("p", aux.size1_in(1)), ca.MX.sym("env", aux.size1_in(3))
    a = dict(zip(aux.name_out(), aux(x, p, t, env)))
    finite = ca.mmin(ca.fabs(x) < ca.inf)
    code = ca.if_else(ca.logic_not(finite), NON_FINITE, ca.if_else(a["Upsilon_im"] <= 0, LIFTED_CLEAR, ca.if_else(
        a["r_u"][2] <= a["zeta_u"], UAV_IN_SEA, VALID)))
    return ca.Function("validity", [x, t, p, env], [code], ["x", "t", "p", "env"], ["code"])


def reason(code: int, t: float, z_u: float) -> str | None:
    """The message of a validity code at t (z_u the UAV's height), None if valid."""
    return {VALID: None,
            NON_FINITE: f"non-finite state at t = {t:.3f} s",
            LIFTED_CLEAR: f"buoy lifted clear of the water at t = {t:.3f} s (immersed volume 0, constraint (32))",
            UAV_IN_SEA: f"UAV at or below the sea surface at t = {t:.3f} s (z_u = {z_u:.3f} m)"}[int(code)]


def period(model: Model, suffix: str, dt: float, n: int) -> ca.Function:
    """n substeps of dt from substep index k0, each followed by the validity check; the plant is
    frozen from the first violation on. (z, taut, T, stop, t_stop, u_c, k0, p, envs, act) ->
    (z, taut, T, stop, t_stop, events): envs has one environment column per substep (a gust varies
    within the period), events one EVENTS column per substep (zero once stopped)."""
    sub, check = substep(model, suffix, dt), validity(model)
    nx = len(model.manifest["state_slack"])
    z0, u_c = ca.MX.sym("z", nx + 4), ca.MX.sym("u_c", 4)
    taut0, T0, stop0, t_stop0, k0 = (ca.MX.sym(s) for s in ("taut", "T", "stop", "t_stop", "k0"))
    p, act = ca.MX.sym("p", sub.size1_in(4)), ca.MX.sym("act", sub.size1_in(6))
    envs = ca.MX.sym("envs", sub.size1_in(5), n)
    zp, taut, T, stop, t_stop, events = z0, taut0, T0, stop0, t_stop0, []
    for j in range(n):
        env = envs[:, j]
        z1, T1, taut1, to_slack, to_taut, t_taut = sub(zp, taut, u_c, (k0 + j) * dt, p, env, act)
        t1 = (k0 + j + 1) * dt
        live = stop == 0
        code = check(z1[:nx], t1, p, env)
        zp, T, taut = ca.if_else(live, z1, zp), ca.if_else(live, T1, T), ca.if_else(live, taut1, taut)
        stop, t_stop = ca.if_else(live, code, stop), ca.if_else(live, t1, t_stop)
        events.append(ca.vertcat(live * to_slack, live * to_taut, t_taut))
    return ca.Function("plant_period", [z0, taut0, T0, stop0, t_stop0, u_c, k0, p, envs, act],
                       [zp, taut, T, stop, t_stop, ca.horzcat(*events)],
                       ["z", "taut", "T", "stop", "t_stop", "u_c", "k0", "p", "envs", "act"],
                       ["z_next", "taut_next", "T_next", "stop_next", "t_stop_next", "events"])
