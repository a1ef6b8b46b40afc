"""The closed loop of ``scenarios.simulate`` -- sensors, the DSVCS (Section 3) and the hybrid
plant -- as one CasADi function per control period, rolled out with ``mapaccum`` in compiled C.

``build_step(plant, ctl)`` gives ``cl_step(z, w, q) -> (z_next, row, events)`` for one control
period (``ctl.dt``, made of ``plant.dt`` substeps); the vectors are laid out by ``layouts``:

* ``z``: the plant state and actuators, the mode (taut), the last tension, the stop code and
  time, and the DSVCS's discrete state (integrators, filters, ramp, coupled flag, previous values);
* ``w``: the period's first substep index, its row of pre-drawn sensor errors and its open-loop
  references (``Schedule.run``, as the DSVCS precomputes them; alpha_bar (46) uses the measured
  buoy height and is formed inside);
* ``q``: parameters p, environment and actuators (no gust: it is a Python callable);
* ``row``: what ``Plant._record`` and the DSVCS log hold at the control instant;
* ``events``: per substep the taut->slack and slack->taut flags and the slack->taut time.

Every substep replicates ``Plant._advance`` with ``Function.if_else`` (only the branch taken is
evaluated): the taut step, the switch to slack when its tension is negative, the slack step and,
on r >= l, the crossing located linearly within the step, the generated plastic ``impact`` and the
rest of the step taut. After every substep the validity checks of ``Plant.invalid`` are made;
from the first violation on the plant part of z is frozen, so the stop's state and time are those
``Plant.run`` ends with.

``compile_rollout`` code-generates ``cl_step.mapaccum(CHUNK)`` and compiles it once through the
project's content-hash cache (the CasADi virtual machine if no compiler works); ``rollout`` calls
it chunk after chunk for a run of any length. p, the environment and the inputs are arguments, so
one library (compiled in about 3 s) serves every scenario, parameter set and duration.
``simulate_compiled`` is ``scenarios.simulate`` through it.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from tempfile import TemporaryDirectory
from collections.abc import Callable
from typing import NamedTuple

import casadi as ca
import numpy as np

from . import scenarios
from .compiled import CompilerMissingWarning, compile_library, default_cache_dir
from .config import ScenarioConfig
from .controller import alpha_bar
from .dsvcs import DSVCS
from .plant import Plant
from .sensors import SIGNALS

REF_KEYS = ("r_ref", "r_dot", "r_ddot", "varphi_ref", "varphi_dot", "varphi_ddot", "u_b_ref", "u_b_dot",
            "z_u_ref", "z_u_dot", "z_u_ddot", "velocity_mode")
AUX_KEYS = ("r_u", "v_u", "uv_b", "Upsilon_im", "zeta_b", "tilt_b")
CHUNK = 50      # control periods per call of the compiled rollout (1 s at 50 Hz)


class Layout:
    """Named slices of a flat vector."""

    def __init__(self, *fields: tuple[str, int]):
        self.slices: dict[str, slice] = {}
        self.size = 0
        for name, n in fields:
            self.slices[name] = slice(self.size, self.size + n)
            self.size += n

    def split(self, v) -> dict:
        """The named parts of v (CasADi column, or numpy along the first axis)."""
        return {k: v[s] for k, s in self.slices.items()}

    def join(self, parts: dict) -> ca.MX:
        return ca.vertcat(*(parts[k] for k in self.slices))


@dataclass(frozen=True)
class Layouts:
    z: Layout
    w: Layout
    q: Layout
    row: Layout


def layouts(plant: Plant) -> Layouts:
    """The vectors of ``cl_step`` for one plant."""
    nx = 2 * plant.n
    z = Layout(("x", nx), ("u_a", 4), ("taut", 1), ("T", 1), ("stop", 1), ("t_stop", 1),
               ("I_dc", 3), ("I_cp", 3), ("I_att", 3), ("coupled", 1), ("ramp", 1), ("tilt_prev", 2),
               ("v_prev", 3), ("vb_prev", 3), ("a_b", 3), ("vz_b", 1), ("u1_est", 1), ("T_hat", 1), ("heading", 3),
               ("first", 1))
    w = Layout(("k0", 1), ("err", len(SIGNALS)), ("ref", len(REF_KEYS)))
    q = Layout(("p", len(plant.p)), ("env", len(plant.env_at(0.0))), ("act", len(plant.act)))
    row = Layout(("x", nx), ("r_u", 3), ("v_u", 3), ("uv_b", 2), ("Upsilon_im", 1), ("zeta_b", 1), ("tilt_b", 2),
                 ("alpha_ref", 1), ("cmd", 3), ("u", 4), ("T", 1), ("taut", 1), ("T_hat", 1), ("w", 1))
    return Layouts(z, w, q, row)


def _generated(plant: Plant, name: str) -> ca.Function:
    """The expression-graph (serialized SX) version of a generated function, for code generation."""
    return _load(str(plant.model.dir / f"{name}.casadi"))


@lru_cache(maxsize=None)
def _load(path: str) -> ca.Function:
    return ca.Function.load(path)


def _param(plant: Plant, p, name: str):
    return p[list(plant.params).index(name)]


def _wrap(x):
    """(x + pi) mod 2 pi - pi with Python's float modulo (result of the divisor's sign)."""
    m = ca.fmod(x + np.pi, 2 * np.pi)
    return ca.if_else(m < 0, m + 2 * np.pi, m) - np.pi


def _substep(plant: Plant, L: Layouts) -> ca.Function:
    """One plant step of dt with the mode switches of (30), as ``Plant._advance``:
    (z, taut, u_c, t, q) -> (z_next, T, taut_next, taut->slack, slack->taut, t_slack->taut)."""
    nx, h = 2 * plant.n, plant.dt
    ir, ird = plant.names.index("r"), plant.names.index("r_d")
    taut_f, slack_f = _generated(plant, "step_taut" + plant.suffix), _generated(plant, "step_slack" + plant.suffix)
    impact = _generated(plant, "impact")
    z, z1, u, t, T, q = (ca.MX.sym(n, k) for n, k in (("z", nx + 4), ("z1", nx + 4), ("u_c", 4), ("t", 1),
                                                        ("T", 1), ("q", L.q.size)))
    Q = L.q.split(q)
    p, env, act = Q["p"], Q["env"], Q["act"]
    l = _param(plant, p, "l")

    # the tether snaps taut within the step: crossing located linearly, impact, the rest taut
    dr = z1[ir] - z[ir]
    s = ca.if_else(dr != 0, ca.fmin(ca.fmax((l - z[ir]) / dr, 0.0), 1.0), 0.0)
    zc = ca.if_else(s > 0, slack_f(z, u, p, t, env, s * h, act), z)
    zc[ir] = l
    tc = t + s * h
    zc = ca.vertcat(impact(zc[:nx], p, tc, env), zc[nx:])
    zc[ird] = 0.0
    zt, Tt = taut_f(zc, u, p, tc, env, (1 - s) * h, act)
    one, zero = ca.MX(1.0), ca.MX(0.0)
    snap = ca.Function("snap", [z, z1, u, t, q], [ca.if_else(s < 1, zt, zc), ca.if_else(s < 1, Tt, 0.0), one, one, tc])
    free = ca.Function("free", [z, z1, u, t, q], [z1, zero, zero, zero, zero])
    z1s = slack_f(z, u, p, t, env, h, act)
    slack = ca.Function("slack", [z, u, t, q], ca.Function.if_else("crossing", snap, free)(
        ca.logic_not(z1s[ir] < l), z, z1s, u, t, q))

    zn, Tn, taut_n, st, t_st = slack(z, u, t, q)
    from_slack = ca.Function("from_slack", [z, u, t, q], [zn, Tn, taut_n, zero, st, t_st])
    keep = ca.Function("keep", [z, z1, T, u, t, q], [z1, T, one, zero, zero, zero])
    goes_slack = ca.Function("goes_slack", [z, z1, T, u, t, q], [zn, Tn, taut_n, one, st, t_st])
    z1t, T1t = taut_f(z, u, p, t, env, h, act)
    from_taut = ca.Function("from_taut", [z, u, t, q], ca.Function.if_else("holds", keep, goes_slack)(
        T1t >= 0, z, z1t, T1t, u, t, q))
    taut = ca.MX.sym("taut")
    return ca.Function("substep", [z, taut, u, t, q], ca.Function.if_else("mode", from_taut, from_slack)(
        taut, z, u, t, q), ["z", "taut", "u_c", "t", "q"],
        ["z_next", "T", "taut_next", "to_slack", "to_taut", "t_taut"])


def _validity_code(plant: Plant, aux: ca.Function, x, t, env, p):
    """``Plant.invalid`` as a code: 0 valid, 1 non-finite, 2 buoy lifted clear (32), 3 UAV at the surface."""
    a = dict(zip(aux.name_out(), aux(x, p, t, env)))
    finite = ca.mmin(ca.fabs(x) < ca.inf)
    return ca.if_else(ca.logic_not(finite), 1, ca.if_else(a["Upsilon_im"] <= 0, 2, ca.if_else(
        a["r_u"][2] <= a["zeta_u"], 3, 0)))


def heading_filter(dt: float, tau_yaw: float, tau_psi: float) -> ca.Function:
    """The buoy-heading estimate (not in the paper; MODEL.md, "Heading filter"): the buoy turns
    towards its pull with a short lag, so varphi through a first-order lag (tau_yaw) predicts psi_b;
    the rest, psi_b minus that, is averaged: the mean of all samples while there are fewer than
    tau_psi/dt, a first-order low-pass (tau_psi) after. (s, psi_b, varphi) -> (psi_hat, s_next),
    s = [lagged varphi, averaged rest, samples so far], zero before the first sample."""
    s, psi_b, varphi = ca.SX.sym("s", 3), ca.SX.sym("psi_b"), ca.SX.sym("varphi")
    lagged = ca.if_else(s[2] == 0, varphi, s[0] + dt / (tau_yaw + dt) * _wrap(varphi - s[0]))
    n = s[2] + 1
    rest = s[1] + ca.fmax(dt / (tau_psi + dt), 1 / n) * _wrap(psi_b - lagged - s[1])
    return ca.Function("heading_filter", [s, psi_b, varphi], [lagged + rest, ca.vertcat(lagged, rest, n)],
                       ["s", "psi_b", "varphi"], ["psi_hat", "s_next"])


def _weight(ctl: DSVCS, Z: dict, new: dict, mode, r, l):
    """The coupling state machine: on a velocity request the position law first pulls the tether to
    r = l; coupled once r >= l - couple_margin, decoupled below l - decouple_margin; the weight
    between the laws ramps over blend_time through a smoothstep (Section 3.2)."""
    new["coupled"] = ca.if_else(r >= l - ctl.couple_margin, 1, ca.if_else(r < l - ctl.decouple_margin, 0,
                                                                          Z["coupled"]))
    target = ca.if_else(ca.logic_and(mode, new["coupled"]), 1.0, 0.0)
    step = ctl.dt / ctl.blend_time
    ramp = ca.fmin(ca.fmax(Z["ramp"] + ca.fmin(ca.fmax(target - Z["ramp"], -step), step), 0.0), 1.0)
    new["ramp"] = ramp
    return ramp * ramp * (3 - 2 * ramp)


def _estimate_tension(plant: Plant, ctl: DSVCS, Z: dict, new: dict, X1, psi_b, Xi, v_u, w, p) -> None:
    """The tension estimate: (66), second case, from the differenced INS velocity and the
    lag-modelled thrust, low-passed (tau_T); zero while the velocity law is not engaged."""
    dt = ctl.dt
    v_prev = ca.if_else(Z["first"], v_u, Z["v_prev"])
    dw_u = ca.dot(_generated(plant, "body_z_axis")(Xi), (v_u - v_prev) / dt)
    new["v_prev"] = v_u
    T_uav = _generated(plant, "tension_estimate")(X1, psi_b, Xi, 0.0, 0.0, dw_u, Z["u1_est"], 0.0, p)[0][1]
    target = ca.if_else(w > 0, ca.fmax(T_uav, 0.0), 0.0)
    new["T_hat"] = Z["T_hat"] + dt / (ctl.tau_T + dt) * (target - Z["T_hat"])


def controller_step(plant: Plant, ctl: DSVCS, L: Layouts) -> ca.Function:
    """The DSVCS step for one period, called by ``dsvcs.DSVCS`` and by the compiled loop: (z, w, q)
    -> (u_c, z with the controller's state updated, row). The laws are controller.py's (``ctl.L``),
    the model terms the generated functions."""
    z, w, q = ca.MX.sym("z", L.z.size), ca.MX.sym("w", L.w.size), ca.MX.sym("q", L.q.size)
    Z, W, Q = L.z.split(z), L.w.split(w), L.q.split(q)
    p, env, dt, first = Q["p"], Q["env"], ctl.dt, Z["first"]
    x, t = Z["x"], W["k0"] * plant.dt
    err = dict(zip(SIGNALS, ca.vertsplit(W["err"])))
    ref = dict(zip(REF_KEYS, ca.vertsplit(W["ref"])))
    true = lambda *names: ca.vertcat(*(x[plant.names.index(n)] for n in names))    # noqa: E731
    meas = lambda n: x[plant.names.index(n)] + err[n]                              # noqa: E731
    new = dict(Z)

    X1 = ca.vertcat(meas("r"), meas("alpha"), meas("varphi"))
    X2 = true("r_d", "alpha_d", "varphi_d")
    psi_b, new["heading"] = heading_filter(dt, ctl.tau_yaw, ctl.tau_psi)(Z["heading"], meas("psi_b"), X1[2])
    aux = _generated(plant, "aux")
    a = dict(zip(aux.name_out(), aux(x, p, t, env)))
    r_u = a["r_u"] + ca.vertcat(err["x_u"], err["y_u"], err["z_u"])
    r_b, v_b = _generated(plant, "buoy_from_uav")(r_u, a["v_u"], X1, X2)               # (9), (10)
    u_b = ca.cos(psi_b) * v_b[0] + ca.sin(psi_b) * v_b[1]
    vb_prev = ca.if_else(first, v_b, Z["vb_prev"])
    a_raw = (v_b - vb_prev) / dt
    a_b = Z["a_b"] + dt / (ctl.tau_a + dt) * (a_raw - Z["a_b"])
    new["a_b"], new["vb_prev"] = a_b, v_b
    new["vz_b"] = Z["vz_b"] + dt / (ctl.tau_heave + dt) * (v_b[2] - Z["vz_b"])
    dv_b = -ca.sin(psi_b) * a_raw[0] + ca.cos(psi_b) * a_raw[1]
    a_bar = alpha_bar()(ca.vertcat(ref["z_u_ref"], r_b[2], ref["r_ref"]), ca.vertcat(  # (46) and its rates
        ref["z_u_dot"], new["vz_b"], ref["r_dot"]), ca.vertcat(ref["z_u_ddot"], a_b[2], ref["r_ddot"]))
    R = ca.vertcat(ca.horzcat(ref["r_ref"], ref["r_dot"], ref["r_ddot"]), a_bar.T,
                   ca.horzcat(ref["varphi_ref"], ref["varphi_dot"], ref["varphi_ddot"]))

    wgt = _weight(ctl, Z, new, ref["velocity_mode"], X1[0], _param(plant, p, "l"))
    Xi = ca.vertcat(meas("phi_u"), meas("theta_u"), meas("psi_u"))
    _estimate_tension(plant, ctl, Z, new, X1, psi_b, Xi, a["v_u"], wgt, p)

    # outer loop (53)/(58) blended, thrust and tilt (60), (62); integrators with anti-windup
    cmd, e_dc, e_cp = ctl.L["outer"](X1, X2, u_b, psi_b, dv_b, a_b, a_raw, R, ca.vertcat(ref["u_b_ref"], ref["u_b_dot"]),
                                     Z["I_dc"], Z["I_cp"], new["T_hat"], wgt, meas("psi_u"), p)[:3]
    new["I_dc"] = Z["I_dc"] + dt * e_dc * (1 - wgt)
    e_cp = ca.vertcat(ca.if_else(ca.fabs(e_cp[0]) > ctl.windup_band, 0.0, e_cp[0]), e_cp[1:])
    new["I_cp"] = Z["I_cp"] + dt * e_cp * wgt

    # attitude (65) with psi_u,c = varphi_bar and the differenced tilt command (47), its rate
    # feedforward weighted by tilt_ff while the position law acts
    tilt_c = cmd[1:3]
    ff = ctl.tilt_ff + (1 - ctl.tilt_ff) * wgt
    tilt_rate = ca.if_else(first, ca.DM.zeros(2), ff * (tilt_c - Z["tilt_prev"]) / dt)
    new["tilt_prev"] = tilt_c
    Xi_ref = ca.vertcat(ca.horzcat(tilt_c[0], tilt_rate[0], 0), ca.horzcat(tilt_c[1], tilt_rate[1], 0), R[2, :])
    tq, e_a = ctl.L["attitude"](Xi, true("phi_u_d", "theta_u_d", "psi_u_d"), Xi_ref, Z["I_att"], X1, new["T_hat"], p)
    new["I_att"] = Z["I_att"] + dt * e_a
    u = ca.vertcat(cmd[0], tq)
    new["u1_est"] = Z["u1_est"] + dt / (Q["act"][0] + dt) * (cmd[0] - Z["u1_est"])     # motor lag model
    new["first"] = 0

    row = L.row.join({"x": x, **{k: a[k] for k in AUX_KEYS}, "alpha_ref": a_bar[0], "cmd": cmd, "u": u,
                      "T": Z["T"], "taut": Z["taut"], "T_hat": new["T_hat"], "w": wgt})
    return ca.Function("dsvcs", [z, w, q], [u, L.z.join(new), row])


def build_step(plant: Plant, ctl: DSVCS) -> ca.Function:
    """``cl_step(z, w, q) -> (z_next, row, events)``: one control period of the closed loop."""
    L = layouts(plant)
    if plant.env.gust is not None:
        raise NotImplementedError("the compiled closed loop takes no gust(t)")
    z, w, q = ca.MX.sym("z", L.z.size), ca.MX.sym("w", L.w.size), ca.MX.sym("q", L.q.size)
    u_c, zc, row = controller_step(plant, ctl, L)(z, w, q)
    Z, Q, nx = L.z.split(zc), L.q.split(q), 2 * plant.n
    sub, aux = _substep(plant, L), _generated(plant, "aux")
    zp, taut, T, stop, t_stop = ca.vertcat(Z["x"], Z["u_a"]), Z["taut"], Z["T"], Z["stop"], Z["t_stop"]
    k0, events = L.w.split(w)["k0"], []
    for j in range(_n_sub(plant, ctl)):
        z1, T1, taut1, to_slack, to_taut, t_taut = sub(zp, taut, u_c, (k0 + j) * plant.dt, q)
        t1 = (k0 + j + 1) * plant.dt
        live = stop == 0
        code = _validity_code(plant, aux, z1[:nx], t1, Q["env"], Q["p"])
        zp, T, taut = ca.if_else(live, z1, zp), ca.if_else(live, T1, T), ca.if_else(live, taut1, taut)
        stop, t_stop = ca.if_else(live, code, stop), ca.if_else(live, t1, t_stop)
        events.append(ca.vertcat(live * to_slack, live * to_taut, t_taut))
    Z.update(x=zp[:nx], u_a=zp[nx:], taut=taut, T=T, stop=stop, t_stop=t_stop)
    return ca.Function("cl_step", [z, w, q], [L.z.join(Z), row, ca.horzcat(*events)],
                       ["z", "w", "q"], ["z_next", "row", "events"])


def compile_rollout(step: ca.Function, cache_dir: Path | None = None) -> ca.Function:
    """``step.mapaccum(CHUNK)`` as compiled C from the content-hash cache (compiled on first use),
    or, with one ``CompilerMissingWarning``, in the CasADi virtual machine."""
    f = step.mapaccum("cl_rollout", CHUNK)
    with TemporaryDirectory() as tmp:
        source = Path(tmp) / f"{f.name()}.c"
        gen = ca.CodeGenerator(source.name)
        gen.add(f)
        gen.generate(tmp + "/")
        try:
            lib = compile_library(source, f.name(), Path(cache_dir or default_cache_dir()))
        except (OSError, RuntimeError) as err:
            warnings.warn(f"could not compile the closed loop: {err}. Falling back to the CasADi "
                          "virtual machine (slower).", CompilerMissingWarning, stacklevel=2)
            return f
    return ca.external(f.name(), str(lib))


class Run(NamedTuple):
    """A compiled run: the columns of ``scenarios.table``, how it ended (``Result.status``), the
    mode switches (``Result.switches``) and the rows of ``cl_step`` by name, one per control step
    (``rows["x"]`` the state at the control instants, shape (n, 20); also the DSVCS's ``T_hat`` and weight ``w``)."""
    table: dict[str, np.ndarray]
    status: str
    switches: list[tuple[float, str]]
    rows: dict[str, np.ndarray]
    plant: Plant | None = None
    ctl: DSVCS | None = None


def _n_sub(plant: Plant, ctl: DSVCS) -> int:
    """Plant steps per control period, as ``Plant.run``."""
    return max(1, int(round(ctl.dt / plant.dt)))


def _n_periods(t_end: float, n_sub: int, dt: float) -> int:
    """The number of controller calls of ``Plant.run``."""
    k = 0
    while k * n_sub * dt < t_end - 1e-12:
        k += 1
    return k


def periods(plant: Plant, ctl: DSVCS, t_end: float, chunk: int) -> tuple[int, np.ndarray]:
    """N, the control periods of a run to t_end (as ``Plant.run``), and their indices padded to
    whole chunks of the rollout."""
    N = _n_periods(t_end, _n_sub(plant, ctl), plant.dt)
    return N, np.arange(-(-N // chunk) * chunk)


def initial_state(plant: Plant, L: Layouts, x0: np.ndarray, u_a0: np.ndarray) -> np.ndarray:
    """z at t = 0: taut (r = l, r_d = 0) as ``Plant.run`` decides it, the DSVCS at rest."""
    z = np.zeros(L.z.size)
    Z = L.z.split(z)
    Z["x"][:], Z["u_a"][:], Z["first"][:] = x0, u_a0, 1.0
    ir, ird, l = plant.names.index("r"), plant.names.index("r_d"), plant.params["l"]
    Z["taut"][:] = float(x0[ir] >= l - 1e-9)
    if Z["taut"][0]:
        Z["x"][ir], Z["x"][ird] = l, 0.0
    return z


def rollout(chunk: ca.Function, plant: Plant, ctl: DSVCS, x0: np.ndarray, u_a0: np.ndarray,
            t_end: float, progress: Callable[[float], None] | None = None
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The N periods of ``Plant.run(x0, ctl, t_end, u_a0=u_a0)`` by ``compile_rollout``'s chunks
    (the last one run past N and cut; none after a validity stop); returns the inputs w and the
    states, rows and events of every period (one column per period, n_sub per period for the
    events). ``progress(t)`` is called after every chunk."""
    L, n_sub, K = layouts(plant), _n_sub(plant, ctl), chunk.size2_in(1)
    N, k = periods(plant, ctl, t_end, K)
    w = step_inputs(plant, ctl, k, ctl.errors)
    q = np.tile(constants(plant)[:, None], (1, K))
    z, out = initial_state(plant, L, x0, u_a0), []
    for c in range(0, len(k), K):
        out.append([np.asarray(o) for o in chunk(z, w[:, c:c + K], q)])
        z = out[-1][0][:, -1]
        if progress:
            progress(min(c + K, N) * n_sub * plant.dt)
        if L.z.split(z)["stop"][0]:
            break
    zs, rows, events = (np.hstack(o) for o in zip(*out))
    return w[:, :N], zs[:, :N], rows[:, :N], events[:, :N * n_sub]


def step_inputs(plant: Plant, ctl: DSVCS, k: np.ndarray, errors: np.ndarray) -> np.ndarray:
    """The inputs w of periods k (one column each): first substep, sensor-error row, references."""
    kc = np.minimum(k, len(errors) - 1)                           # as DSVCS clamps its row index
    return np.vstack([k * _n_sub(plant, ctl), errors[kc].T, [ctl.refs[r][kc] for r in REF_KEYS]])


def constants(plant: Plant) -> np.ndarray:
    """The input q: parameters, environment and actuator constants."""
    return np.concatenate([plant.p, plant.env_at(0.0), plant.act])


def ending(plant: Plant, zs: np.ndarray) -> tuple[int, str]:
    """How many periods of the states zs to keep, and how the run ended: cut after the period of
    the first validity violation, with ``Plant.run``'s reason."""
    Z = layouts(plant).z.split(zs)
    if not np.any(Z["stop"]):
        return zs.shape[1], "completed"
    i = int(np.argmax(Z["stop"][0] != 0))
    t = float(Z["t_stop"][0, i])
    return i + 1, plant.invalid(Z["x"][:, i], t) or f"invalid state at t = {t:.3f} s"


def _switches(plant: Plant, n_sub: int, w: np.ndarray, events: np.ndarray, n: int) -> list[tuple[float, str]]:
    """``Result.switches`` of the first n periods."""
    out = []
    for i in range(n):
        ev = events[:, i * n_sub:(i + 1) * n_sub]
        for j in range(n_sub):
            if ev[0, j]:
                out.append(((int(w[0, i]) + j) * plant.dt, "taut->slack"))
            if ev[1, j]:
                out.append((float(ev[2, j]), "slack->taut"))
    return out


def simulate_compiled(name: str | Path | ScenarioConfig, seed: int | None = None, noise: bool | None = None,
                      duration: float | None = None, params: dict | None = None,
                      cache_dir: Path | None = None, progress: Callable[[float], None] | None = None) -> Run:
    """``scenarios.simulate`` through the compiled closed loop; ``Run.table`` is ``scenarios.table``'s."""
    sc = name if isinstance(name, ScenarioConfig) else scenarios.scenario(name)
    plant, ctl, x0, hover, T_end = scenarios.setup(sc, seed, noise, duration, params)
    w, zs, rows, events = rollout(compile_rollout(build_step(plant, ctl), cache_dir), plant, ctl, x0, hover, T_end,
                                  progress)
    n, status, R, table = finish(plant, ctl, w, zs, rows)
    return Run(table, status, _switches(plant, _n_sub(plant, ctl), w, events, n), {k: v.T for k, v in R.items()},
               plant, ctl)


def finish(plant: Plant, ctl: DSVCS, w: np.ndarray, zs: np.ndarray, rows: np.ndarray
           ) -> tuple[int, str, dict[str, np.ndarray], dict[str, np.ndarray]]:
    """A rollout's periods kept and its status (``ending``), its rows by name and the columns of
    ``scenarios.table``, from the inputs w, states zs and rows of its periods."""
    n, status = ending(plant, zs)
    R = layouts(plant).row.split(rows[:, :n])
    aux = {k: R[k].T for k in ("r_u", "uv_b", "Upsilon_im", "zeta_b", "tilt_b")}
    table = scenarios.columns(plant, ctl, w[0, :n] * plant.dt, R["x"].T, aux, R["alpha_ref"][0], R["cmd"].T,
                              R["u"].T, R["T"][0], R["taut"][0])
    return n, status, R, table
