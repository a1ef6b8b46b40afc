"""The printed controller and constraint equations against what the runtime computes.

The printed term (``paper.PRINTED``, SymPy) is evaluated with numpy at N_POINTS random points
and compared with the value the runtime computes there: the generated controller terms
(``terms_cp``, ``terms_ur``), the control laws (``control.laws``), the reference schedule and the
plant's mode switches (``sim.hybrid``). Agreement: relative difference below TOL. The
derivation imports the runtime here, never the other way round.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Callable

import numpy as np
import sympy as sp

from . import paper
from . import symbols as S

N_POINTS = 12
TOL = 1e-9
SEED = 16


@dataclass
class NumCheck:
    key: str
    printed: sp.Matrix
    runtime: Callable[[dict], np.ndarray]   # the runtime's value at a point (symbol name -> value)
    sample: Callable[[np.random.Generator], dict]
    where: str = ""
    both: bool = False          # an inequality: the points must reach both of its outcomes


@lru_cache(maxsize=None)
def _model():
    from tethered_uav.model.generated import Model
    return Model()


def _params(rng: np.random.Generator) -> dict:
    """Table 1 scaled by U(0.7, 1.3) (g, rho_w kept), with hinge offsets and rotor damping switched on."""
    from tethered_uav.model.parameters import parameters
    p = {k: (v if k in ("g", "rho_w", "wet") or k in S.SWITCHES else v * rng.uniform(0.7, 1.3))
         for k, v in parameters("table1").items()}
    p.update({f"{c}_GH_u": rng.uniform(-0.2, 0.2) for c in "xyz"})
    p.update({f"D_u{i}": rng.uniform(0.05, 0.3) for i in (4, 5, 6)})
    return p


def _p(v: dict) -> np.ndarray:
    return np.array([v[n] for n in _model().manifest["params"]], float)


def _angles(rng, v: dict) -> dict:
    v.update(r=v["l"], alpha=rng.uniform(-1.2, 1.2), varphi=rng.uniform(-np.pi, np.pi), r_d=0.0,
             alpha_d=rng.uniform(-1, 1), varphi_d=rng.uniform(-1, 1), psi_b=rng.uniform(-np.pi, np.pi),
             z_b_dd=rng.uniform(-2, 2), dv_b=rng.uniform(-2, 2))
    return v


def _X(v: dict) -> tuple[np.ndarray, np.ndarray]:
    return np.array([v["r"], v["alpha"], v["varphi"]]), np.array([v["r_d"], v["alpha_d"], v["varphi_d"]])


def _gain_values(rng, prefix: str) -> dict:
    return {f"{prefix}{i}": rng.uniform(0.5, 20) for i in (1, 2, 3)}


# (57): b', Phi', H' of the generated terms_cp
def _sample_57(rng):
    return _angles(rng, _params(rng))


def _run_57(v):
    X1, X2 = _X(v)
    out = _model().casadi("terms_cp")(X1, X2, v["psi_b"], v["dv_b"], [0, 0, v["z_b_dd"]], _p(v))
    return np.hstack([np.array(out[k]) for k in (4, 5, 6)])


# (58): the velocity law of control.laws (w = 1, no clamps, k_v = 1, no bound on the surge acceleration)
_GAINS = np.random.default_rng(SEED)
_G58 = {**_gain_values(_GAINS, "kPv"), **_gain_values(_GAINS, "kIv"), **_gain_values(_GAINS, "kDv"), "kDv1": 0.0}
_G65 = {**_gain_values(_GAINS, "kPa"), **_gain_values(_GAINS, "kIa"), **_gain_values(_GAINS, "kDa")}


@lru_cache(maxsize=None)
def _laws():
    from tethered_uav.control.laws import Gains, laws
    g = Gains(kP_v=tuple(_G58[f"kPv{i}"] for i in (1, 2, 3)), kI_v=tuple(_G58[f"kIv{i}"] for i in (1, 2, 3)),
              kD_v=tuple(_G58[f"kDv{i}"] for i in (1, 2, 3)), kP_att=tuple(_G65[f"kPa{i}"] for i in (1, 2, 3)),
              kI_att=tuple(_G65[f"kIa{i}"] for i in (1, 2, 3)), kD_att=tuple(_G65[f"kDa{i}"] for i in (1, 2, 3)),
              du_max=np.inf)
    return laws(_model(), g)


def _sample_58(rng):
    v = {**_angles(rng, _params(rng)), **_G58}
    v.update(u_b=rng.uniform(0, 5), T_hat=rng.uniform(0, 60), ref=rng.uniform(-1, 1, (3, 3)),
             ref_u=rng.uniform(0, 5, 2), I_cp=rng.uniform(-1, 1, 3))
    ref = v["ref"]
    e = [v["u_b"] - v["ref_u"][0], v["alpha"] - ref[1, 0], v["varphi"] - ref[2, 0]]
    ed = [0.0, v["alpha_d"] - ref[1, 1], v["varphi_d"] - ref[2, 1]]
    xdd = [v["ref_u"][1], ref[1, 2], ref[2, 2]]
    for i in range(3):
        v[f"e{i + 1}"], v[f"eI{i + 1}"], v[f"ed{i + 1}"], v[f"Xdd{i + 1}"] = e[i], v["I_cp"][i], ed[i], xdd[i]
    return v


def _run_58(v):
    X1, X2 = _X(v)
    a_b = [0, 0, v["z_b_dd"]]
    out = _laws()["outer"](X1, X2, v["u_b"], v["psi_b"], v["dv_b"], a_b, a_b, v["ref"], v["ref_u"], np.zeros(3),
                           v["I_cp"], v["T_hat"], 1.0, 0.0, _p(v), 1.0, 1.0, 0.0, 0.0)
    return np.array(out[3])


# (63)-(65): the generated terms_ur and the attitude law
def _sample_ur(rng):
    v = _angles(rng, _params(rng))
    for n in ("phi_u", "theta_u"):
        v[n], v[n + "_d"] = rng.uniform(-0.6, 0.6), rng.uniform(-1, 1)
    v["psi_u"], v["psi_u_d"] = rng.uniform(-np.pi, np.pi), rng.uniform(-1, 1)
    return v


def _Xi(v):
    return [v["phi_u"], v["theta_u"], v["psi_u"]], [v["phi_u_d"], v["theta_u_d"], v["psi_u_d"]]


def _run_63(v):
    Xi, Xi_d = _Xi(v)
    M, H, Phi, _ = _model().casadi("terms_ur")(Xi, Xi_d, _X(v)[0], _p(v))
    return np.hstack([np.array(M), np.array(Phi), np.array(H)])


def _run_64(v):
    Xi, Xi_d = _Xi(v)
    return np.array(_model().casadi("terms_ur")(Xi, Xi_d, _X(v)[0], _p(v))[3])


def _sample_65(rng):
    v = {**_sample_ur(rng), **_G65}
    Xi, Xi_d = _Xi(v)
    ref = np.column_stack([np.array(Xi) - rng.uniform(-0.5, 0.5, 3), rng.uniform(-1, 1, (3, 2))])
    v.update(ref_att=ref, I_att=rng.uniform(-1, 1, 3), T_hat=rng.uniform(0, 60))
    for i in range(3):
        v[f"e{i + 1}"], v[f"eI{i + 1}"] = Xi[i] - ref[i, 0], v["I_att"][i]
        v[f"ed{i + 1}"], v[f"Xdd{i + 1}"] = Xi_d[i] - ref[i, 1], ref[i, 2]
    return v


def _run_65(v):
    Xi, Xi_d = _Xi(v)
    out = _laws()["attitude"](Xi, Xi_d, v["ref_att"], v["I_att"], _X(v)[0], v["T_hat"], _p(v))
    return np.array(out[0])


# (47): the reference schedule's psi_u_bar
def _sample_47(rng):
    return {"t_grid": np.sort(rng.uniform(0, 100, 50)).round(2)}


def _run_47(v):
    from tethered_uav.control.references import Schedule
    ts = np.arange(0, 100, 0.02)
    out = Schedule.C1().run(ts, substeps=2)
    idx = np.searchsorted(ts, v["t_grid"])
    v["varphi_bar"] = out["varphi_ref"][idx]
    return out["psi_u_ref"][idx]


# (30), (32): the plant's taut/slack switch and its strict validity
@lru_cache(maxsize=None)
def _hybrid():
    from tethered_uav.sim import hybrid
    from tethered_uav.sim.plant import Plant
    pl = Plant()
    return pl, hybrid.substep(pl.model, "", pl.dt), hybrid.validity(pl.model, strict=True), hybrid.LIFTED_CLEAR


def _sample_30(rng):
    pl, *_ = _hybrid()
    x = pl.state(z_b=rng.uniform(-0.05, 0.05), alpha=rng.uniform(0.2, 1.2), varphi=rng.uniform(-np.pi, np.pi),
                 theta_u=rng.uniform(-0.6, 0.6), phi_u=rng.uniform(-0.6, 0.6), alpha_d=rng.uniform(-1, 1),
                 x_b_d=rng.uniform(-2, 2))
    u_a = np.array([rng.uniform(0, 110), 0, 0, 0])
    return {"z": np.concatenate([x, u_a]), "u_c": u_a}


def _run_30(v):
    pl, sub, *_ = _hybrid()
    env = pl.env_at(0.0)
    T = float(pl.model.casadi("step_taut")(v["z"], v["u_c"], pl.p, 0.0, env, pl.dt, pl.act)[1])
    v["T"] = T
    out = sub(v["z"], 1, v["u_c"], 0.0, pl.p, env, pl.act)
    return np.array([1.0 - float(out[3])])


def _sample_32(rng):
    pl, *_ = _hybrid()
    return {"x": pl.state(z_b=rng.uniform(-0.2, 0.4), alpha=0.7)}


def _run_32(v):
    pl, _, valid, lifted = _hybrid()
    v["Upsilon_im"] = float(np.ravel(pl.aux(v["x"], 0.0)["Upsilon_im"])[0])
    return np.array([float(int(valid(v["x"], 0.0, pl.p, pl.env_at(0.0))) != lifted)])


def checks() -> list[NumCheck]:
    pr = lambda k: sp.Matrix(paper.PRINTED[k].expr)           # noqa: E731
    holds = lambda g: sp.Matrix([sp.Piecewise((1, g > 0), (0, True))])   # noqa: E731
    return [
        NumCheck("(30)", holds(S.T), _run_30, _sample_30,
                 "the plant holds the taut mode (sim.hybrid.substep) where T of the taut step > 0", both=True),
        NumCheck("(32)", holds(paper.Upsilon_im), _run_32, _sample_32,
                 "the strict plant is valid (sim.hybrid.validity) where the immersed volume > 0", both=True),
        NumCheck("(47)", pr("(47)"), _run_47, _sample_47, "control.references.Schedule (C1) psi_u_ref"),
        NumCheck("(57)", pr("(57)"), _run_57, _sample_57, "generated terms_cp b', Phi', H'"),
        NumCheck("(58)", pr("(58)"), _run_58, _sample_58,
                 "control.laws outer, w = 1, no clamps, k'_D,u_b = 0 (Section 4.1), random gains"),
        NumCheck("(63)", pr("(63)"), _run_63, _sample_ur, "generated terms_ur M_ur, Phi_ur, H_ur; r_GH,u, D_u,4-6 on"),
        NumCheck("(64)", pr("(64)"), _run_64, _sample_ur, "generated terms_ur b''"),
        NumCheck("(65)", pr("(65)"), _run_65, _sample_65, "control.laws attitude, random gains"),
    ]


def max_relative_difference(c: NumCheck, printed: sp.Matrix | None = None, n: int = N_POINTS) -> float:
    """max over n random points of |printed - runtime| / max(1, |printed|, |runtime|); inf if the shapes
    differ, or if an inequality's points reach only one of its outcomes."""
    expr = c.printed if printed is None else printed
    syms = sorted(expr.free_symbols, key=lambda s: s.name)
    f = sp.lambdify(syms, expr, modules="numpy", cse=True)
    rng = np.random.default_rng(SEED)
    worst, seen = 0.0, set()
    for _ in range(n):
        v = c.sample(rng)
        got = np.asarray(c.runtime(v), float).reshape(-1)
        seen.update(got.tolist())
        want = np.array(f(*[v[s.name] for s in syms]), float).reshape(-1)
        if got.shape != want.shape:
            return float("inf")
        worst = max(worst, float(np.max(np.abs(want - got) / np.maximum(1, np.maximum(abs(want), abs(got))))))
    return worst if len(seen) > 1 or not c.both else float("inf")


def agrees(c: NumCheck, printed: sp.Matrix | None = None) -> bool:
    return max_relative_difference(c, printed) < TOL
