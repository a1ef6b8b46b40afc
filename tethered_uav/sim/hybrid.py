"""The hybrid taut/slack, wet/airborne step of the plant, defined once in CasADi.

``substep`` is one plant step of dt with the mode switches of (30): the taut step, the switch to
slack when its tension would turn negative, the slack step and, on r >= l, the crossing located
linearly within the step, the generated plastic ``impact`` and the rest of the step taut
(``Function.if_else``: only the branch taken is evaluated). ``after_step`` follows the hull's
wetting (MODEL.md, "Leaving the water"): the hull leaves the water when its immersed volume
reaches zero and re-enters when it is positive again; with the ``wetted`` immersion the plant's
wetting W (the parameter ``wet``, 1 wet, 0 airborne) switches with it and the entry applies the
generated ``slam``; with the ``authors`` immersion W stays 1 (their saturated immersion) and the
excursions are only recorded. It also codes the model's validity: a non-finite state, the UAV at
or below the sea surface, and, if ``strict``, the buoy lifted clear of the water (32). ``period``
chains the substeps of one control period and freezes the plant from the first violation on, so
that the stop's state and time are kept.

The Python-stepped plant (``Plant.run``) and the compiled closed loop (``closed_loop``) both call
``period``; nothing of the step is written a second time.
"""
from __future__ import annotations

from collections.abc import Mapping

import casadi as ca
import numpy as np

from ..model.generated import Model
from ..model.parameters import SWITCHES

VALID, NON_FINITE, LIFTED_CLEAR, UAV_IN_SEA = 0, 1, 2, 3
# rows of period's events, one column per substep: tether switches, and the hull's exits from and
# entries into the water, airborne after the substep, the bottom's clearance above the surface
EVENTS = ("to_slack", "to_taut", "t_taut", "exit", "entry", "airborne", "clearance")
IMMERSIONS = ("wetted", "authors")    # W follows the hull; W = 1 always (the authors' saturated immersion)
# the snap of the tether: the plastic impact of the generated ``impact`` (the two bodies share the radial
# momentum), or the authors' restart (every rate kept, the buoy's velocity with them, and r_dot dropped)
IMPACTS = ("plastic", "authors")
AUX_KEYS = ("Upsilon_im", "clearance", "r_u", "zeta_u")     # the generated aux outputs the checks read
Fixed = tuple[tuple[str, float], ...]   # (entry of p or env, value) pairs built into a step as constants


def fixed_inputs(model: Model, params: Mapping[str, float], env: np.ndarray) -> Fixed:
    """The entries of p and env a plant's step is built with as constants (``Model.specialized``): the
    plant switches (a Piecewise of the generated model each: only the branch taken is computed) and the
    wave components of amplitude 0 (their terms vanish; the environment's waves never change, a gust
    only the wind). The wetting W stays an input under both immersions, so that the two give the same
    run while the hull stays wet (folding W = 1 would save 9 of 5600 instructions)."""
    out = [(k, float(params[k])) for k in SWITCHES]
    e = dict(zip(model.manifest["env"], np.asarray(env, float).tolist()))
    for n in range(1, model.n_waves + 1):
        if e[f"A_{n}"] == 0.0:
            out += [(k, e[k]) for k in (f"A_{n}", f"omega_{n}", f"psi_w{n}", f"sigma_{n}")]
    return tuple(out)


def n_sub(control_dt: float, dt: float) -> int:
    """Plant steps per control period."""
    return max(1, int(round(control_dt / dt)))


def n_periods(t_end: float, n: int, dt: float) -> int:
    """The number of control periods of n plant steps of dt that reach t_end."""
    k = 0
    while k * n * dt < t_end - 1e-12:
        k += 1
    return k


def substep(model: Model, suffix: str, dt: float, fixed: Fixed = (), impact: str = "plastic",
            rad: tuple[float, ...] = ()) -> ca.Function:
    """(z, taut, u_c, t, p, env, act) -> (z_next, T, taut_next, to_slack, to_taut, t_taut); z is the
    state and the actuators (and, with ``suffix`` "_bem", the radiation memory's states, continuous
    through the snap and the slam); the generated steps with the entries ``fixed`` of p and env folded
    in (and the radiation fits ``rad`` of hydro = "bem"); ``impact`` (IMPACTS) the rule at the snap."""
    names, params = list(model.manifest["state_slack"]), list(model.manifest["params"])
    nx, ir, ird, il = len(names), names.index("r"), names.index("r_d"), params.index("l")
    fx = dict(fixed)
    bound = {"rad": rad} if rad else None
    taut_f, slack_f = (model.specialized(f"step_{k}{suffix}", fx, bound=bound) for k in ("taut", "slack"))
    nz = taut_f.size1_in(0)
    if impact not in IMPACTS:
        raise ValueError(f"impact must be one of {IMPACTS}, not {impact!r}")
    z, z1, u, t, T = (ca.MX.sym(n, k) for n, k in (("z", nz), ("z1", nz), ("u_c", 4), ("t", 1), ("T", 1)))
    p, env, act = (ca.MX.sym(n, taut_f.size1_in(i)) for n, i in (("p", 2), ("env", 4), ("act", 6)))
    l = p[il]
    # the tether's switching thresholds (parameters taut_margin, slack_tension; 0 and 0 by default, the
    # authors' plant 0.003 m and -0.01 N): slack -> taut once r >= l + taut_margin, the crossing located there
    # and r set to l; taut -> slack once the tension T < slack_tension
    r_taut, T_slack = l + p[params.index("taut_margin")], p[params.index("slack_tension")]

    def fn(name, args, out):
        return ca.Function(name, [*args, p, env, act], out)

    # the tether snaps taut within the step: crossing located linearly, impact, the rest taut
    dr = z1[ir] - z[ir]
    s = ca.if_else(dr != 0, ca.fmin(ca.fmax((r_taut - z[ir]) / dr, 0.0), 1.0), 0.0)
    zc = ca.if_else(s > 0, slack_f(z, u, p, t, env, s * dt, act), z)
    zc[ir] = l
    tc = t + s * dt
    if impact == "plastic":
        zc = ca.vertcat(model.specialized("impact", fx)(zc[:nx], p, tc, env), zc[nx:])
    zc[ird] = 0.0                          # taut: r_dot = 0 (the authors' restart: only that)
    zt, Tt = taut_f(zc, u, p, tc, env, (1 - s) * dt, act)
    one, zero = ca.MX(1.0), ca.MX(0.0)
    snap = fn("snap", [z, z1, u, t], [ca.if_else(s < 1, zt, zc), ca.if_else(s < 1, Tt, 0.0), one, one, tc])
    free = fn("free", [z, z1, u, t], [z1, zero, zero, zero, zero])
    z1s = slack_f(z, u, p, t, env, dt, act)
    slack = fn("slack", [z, u, t], ca.Function.if_else("crossing", snap, free)(
        ca.logic_not(z1s[ir] < r_taut), z, z1s, u, t, p, env, act))

    zn, Tn, taut_n, st, t_st = slack(z, u, t, p, env, act)
    from_slack = fn("from_slack", [z, u, t], [zn, Tn, taut_n, zero, st, t_st])
    keep = fn("keep", [z, z1, T, u, t], [z1, T, one, zero, zero, zero])
    goes_slack = fn("goes_slack", [z, z1, T, u, t], [zn, Tn, taut_n, one, st, t_st])
    z1t, T1t = taut_f(z, u, p, t, env, dt, act)
    from_taut = fn("from_taut", [z, u, t], ca.Function.if_else("holds", keep, goes_slack)(
        T1t >= T_slack, z, z1t, T1t, u, t, p, env, act))
    taut = ca.MX.sym("taut")
    out = ca.Function.if_else("mode", from_taut, from_slack)(taut, z, u, t, p, env, act)
    return ca.Function("substep", [z, taut, u, t, p, env, act], out, ["z", "taut", "u_c", "t", "p", "env", "act"],
                       ["z_next", "T", "taut_next", "to_slack", "to_taut", "t_taut"])


def with_wetting(model: Model, p: ca.MX, wet: ca.MX) -> ca.MX:
    """p with its entry ``wet`` (the hull's wetting W) set to wet."""
    i = list(model.manifest["params"]).index("wet")
    return ca.vertcat(p[:i], wet, p[i + 1:])


def aux_outputs(model: Model, fixed: Fixed = (), keys: tuple[str, ...] = AUX_KEYS) -> ca.Function:
    """The generated ``aux`` of a plant step built with ``fixed``, with only the outputs ``keys``
    (default those a step's checks read)."""
    return model.specialized("aux", dict(fixed), keys)


def validity(model: Model, strict: bool = False) -> ca.Function:
    """(x, t, p, env) -> code: VALID, NON_FINITE, UAV_IN_SEA or, if strict, LIFTED_CLEAR (immersed
    volume 0, (32))."""
    aux = aux_outputs(model)
    x, t = ca.MX.sym("x", aux.size1_in(0)), ca.MX.sym("t")
    p, env = ca.MX.sym("p", aux.size1_in(1)), ca.MX.sym("env", aux.size1_in(3))
    a = dict(zip(aux.name_out(), aux(x, p, t, env)))
    return ca.Function("validity", [x, t, p, env], [_code(x, a, strict)], ["x", "t", "p", "env"], ["code"])


def _code(x: ca.MX, a: dict, strict: bool) -> ca.MX:
    finite = ca.mmin(ca.fabs(x) < ca.inf)
    clear = ca.if_else(a["Upsilon_im"] <= 0, LIFTED_CLEAR, VALID) if strict else ca.MX(VALID)
    return ca.if_else(ca.logic_not(finite), NON_FINITE, ca.if_else(a["r_u"][2] <= a["zeta_u"], UAV_IN_SEA, clear))


def after_step(model: Model, immersion: str, strict: bool, fixed: Fixed = ()) -> ca.Function:
    """(x, taut, wet, t, p, env) -> (x, wet_next, exit, entry, clearance, code): the hull's wetting
    after a plant step that ends at t, the slam on entry (``wetted`` only) and the validity code."""
    if immersion not in IMMERSIONS:
        raise ValueError(f"immersion must be one of {IMMERSIONS}, not {immersion!r}")
    aux, slam = aux_outputs(model, fixed), model.specialized("slam", dict(fixed))
    x, taut, wet, t = ca.MX.sym("x", aux.size1_in(0)), ca.MX.sym("taut"), ca.MX.sym("wet"), ca.MX.sym("t")
    p, env = ca.MX.sym("p", aux.size1_in(1)), ca.MX.sym("env", aux.size1_in(3))
    a = dict(zip(aux.name_out(), aux(x, p, t, env)))
    wet_next = a["Upsilon_im"] > 0
    exit_, entry = wet * ca.logic_not(wet_next), ca.logic_not(wet) * wet_next
    if immersion == "wetted":
        args = [x, p, t, env, taut]
        hit = ca.Function("hit", args, [slam(x, p, t, env, taut)])
        miss = ca.Function("miss", args, [x])
        x_next = ca.Function.if_else("slam_if", hit, miss)(entry, *args)
    else:
        x_next = x
    code = _code(x_next, a, strict)
    return ca.Function("after_step", [x, taut, wet, t, p, env], [x_next, wet_next, exit_, entry, a["clearance"], code],
                       ["x", "taut", "wet", "t", "p", "env"], ["x_next", "wet_next", "exit", "entry", "clearance", "code"])


def reason(code: int, t: float, z_u: float) -> str | None:
    """The message of a validity code at t (z_u the UAV's height), None if valid."""
    return {VALID: None,
            NON_FINITE: f"non-finite state at t = {t:.3f} s",
            LIFTED_CLEAR: f"buoy lifted clear of the water at t = {t:.3f} s (immersed volume 0, constraint (32))",
            UAV_IN_SEA: f"UAV at or below the sea surface at t = {t:.3f} s (z_u = {z_u:.3f} m)"}[int(code)]


def period(model: Model, suffix: str, dt: float, n: int, immersion: str = "wetted", strict: bool = False,
           fixed: Fixed = (), impact: str = "plastic", rad: tuple[float, ...] = ()) -> ca.Function:
    """n substeps of dt from substep index k0, each followed by ``after_step``; the plant is frozen
    from the first violation on. (z, taut, wet, T, stop, t_stop, u_c, k0, p, envs, act) ->
    (z, taut, wet, T, stop, t_stop, events): envs has one environment column per substep (a gust
    varies within the period), events one EVENTS column per substep (zero once stopped). The
    entries ``fixed`` of p and env (``fixed_inputs``) are built in as constants and not read; ``impact``
    the rule at the snap (IMPACTS); ``rad`` the radiation fits of hydro = "bem" (``substep``)."""
    sub, after = substep(model, suffix, dt, fixed, impact, rad), after_step(model, immersion, strict, fixed)
    nx = len(model.manifest["state_slack"])
    z0, u_c = ca.MX.sym("z", sub.size1_in(0)), ca.MX.sym("u_c", 4)
    taut0, wet0, T0, stop0, t_stop0, k0 = (ca.MX.sym(s) for s in ("taut", "wet", "T", "stop", "t_stop", "k0"))
    p, act = ca.MX.sym("p", sub.size1_in(4)), ca.MX.sym("act", sub.size1_in(6))
    envs = ca.MX.sym("envs", sub.size1_in(5), n)
    zp, taut, wet, T, stop, t_stop, events = z0, taut0, wet0, T0, stop0, t_stop0, []
    for j in range(n):
        env = envs[:, j]
        pw = with_wetting(model, p, wet) if immersion == "wetted" else p
        z1, T1, taut1, to_slack, to_taut, t_taut = sub(zp, taut, u_c, (k0 + j) * dt, pw, env, act)
        t1 = (k0 + j + 1) * dt
        x1, wet1, exit_, entry, clear, code = after(z1[:nx], taut1, wet, t1, p, env)
        z1 = ca.vertcat(x1, z1[nx:])
        live = stop == 0
        zp, T, taut = ca.if_else(live, z1, zp), ca.if_else(live, T1, T), ca.if_else(live, taut1, taut)
        wet = ca.if_else(live, wet1, wet)
        stop, t_stop = ca.if_else(live, code, stop), ca.if_else(live, t1, t_stop)
        events.append(ca.vertcat(live * to_slack, live * to_taut, t_taut, live * exit_, live * entry,
                                 live * ca.logic_not(wet1), clear))
    return ca.Function("plant_period", [z0, taut0, wet0, T0, stop0, t_stop0, u_c, k0, p, envs, act],
                       [zp, taut, wet, T, stop, t_stop, ca.horzcat(*events)],
                       ["z", "taut", "wet", "T", "stop", "t_stop", "u_c", "k0", "p", "envs", "act"],
                       ["z_next", "taut_next", "wet_next", "T_next", "stop_next", "t_stop_next", "events"])


def excursions(events: np.ndarray, dt: float) -> dict:
    """The hull's excursions out of the water from period's events of consecutive substeps (column j
    the substep ending at (j + 1) dt): exits, entries, their times, the total airborne time (the
    substeps begun in the air: the sum of entry minus exit times) and the highest clearance of the
    bottom above the surface at the end of a substep in the air."""
    ev = dict(zip(EVENTS, np.asarray(events, float)))
    air, exit_, entry = ev["airborne"] > 0, ev["exit"] > 0, ev["entry"] > 0
    times = (np.arange(air.size) + 1) * dt
    return {"water_exits": int(np.sum(exit_)), "water_entries": int(np.sum(entry)),
            "exit_times_s": [round(float(t), 6) for t in times[exit_]],
            "airborne_time_s": float(np.sum((air & ~exit_) | entry) * dt),
            "highest_clearance_m": float(np.max(ev["clearance"][air])) if air.any() else 0.0}


def summary(exc: dict) -> str:
    """One line naming a run's excursions out of the water."""
    if not exc["water_exits"]:
        return "buoy stayed in the water"
    return (f"buoy left the water {exc['water_exits']} time(s), airborne {exc['airborne_time_s']:.2f} s in all, "
            f"highest clearance {exc['highest_clearance_m']:.3f} m")
