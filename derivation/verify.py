"""Compare every printed equation of the paper with the derivation; write ERRATA.md.

A printed term agrees when printed - derived vanishes at N_POINTS random points evaluated
with 30 significant digits (after the placeholder entries M_b,ij, D_b,ij, M_u,ij of the
printed coupled equations are replaced by the derived ones, so each equation is judged on
its own). The control laws, references and constraints are compared with what the runtime computes
(``verify_runtime``); Section 4.1's gains with the authors' code (``gain_erratum``). Every numbered
equation is covered (``unchecked`` lists what is not). Run:
``python -m derivation.verify [--errata generated/ERRATA.md]``.
"""
from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import mpmath
import numpy as np
import sympy as sp

from . import paper, terms, verify_runtime, water
from . import symbols as S
from .equations import dotted_names
from .immersion import radiation, wetted_area
from .model import build, ittc
from .rotations import R1, R2, Rz, spherical_basis

N_POINTS = 20
DPS = 30
P = S.P
BUOY_ANGLE_RATES = {S.phi_b_d: 0, S.theta_b_d: 0, S.psi_b_d: 0}
STILL_BUOY_TILT = {S.phi_b_d: 0, S.theta_b_d: 0}


@dataclass
class Check:
    key: str                 # key of paper.PRINTED, or a label for a composed check
    printed: sp.Matrix
    derived: sp.Matrix
    where: str = ""          # conditions of the comparison
    judgement: str = ""      # one line, for a term that differs
    sub: dict | None = None  # placeholder substitution applied to the printed term (and its correction)
    args: tuple = ()         # arguments of a callable correction ((23): M_b, eta, eta_dot)
    tf: object = None        # what was done to the printed term, done to its correction too
    proof: str = ""          # how the correction was proved


# Every term that differs carries its correction in paper.ERRATA (printed + correction =
# derived, proved below); verify() fails loudly if a term differs without one, if a corrected
# term agrees, or if a correction does not close the difference.
JUDGEMENTS = {k: "; ".join(f"{p.kind}: {p.what}" for p in e.parts) for k, e in paper.ERRATA.items()}


# Every numbered equation and appendix term of the paper (its equation tags), for the list of
# what is not checked.
PAPER_EQUATIONS = tuple(f"({n})" for n in (
    *range(1, 10), "10a", "10b", *range(11, 45), "45a", "45b", "45c", "45d", "45e", *range(46, 52), 55,
    *range(56, 68), "A1", "A2", "B3", "C4", "C5", "C6", "C7a", "C7b", "C7c", *(f"C{i}" for i in range(8, 13)),
    *(f"D{i}" for i in range(13, 19))))


def unchecked(keys) -> list[str]:
    """Equations of PAPER_EQUATIONS that no check covers (a key "(C4)-(C5)" covers both)."""
    covered = set()
    for k in keys:
        head = k.split(" ")[0]
        covered.update(head.split("-") if head.count("(") > 1 else [head])
    return [e for e in PAPER_EQUATIONS if e not in covered]


PAPER_PLANT = {P["wet"]: 1, **{P[k]: 0 for k in S.SWITCHES}}


_PAPER_MEMO: dict[sp.Basic, sp.Basic] = {}


def _paper(e: sp.Basic) -> sp.Basic:
    """``e.xreplace(PAPER_PLANT)``, remembering every subexpression's result: the checks share the
    model's large subexpressions, and rebuilding each of their Max/Min afresh took most of verify's time."""
    hit = _PAPER_MEMO.get(e)
    if hit is None:
        if e in PAPER_PLANT:
            hit = PAPER_PLANT[e]
        else:
            args = tuple(_paper(a) for a in e.args)
            hit = e.func(*args) if any(a is not b for a, b in zip(args, e.args)) else e
        _PAPER_MEMO[e] = hit
    return hit


def _m(x) -> sp.Matrix:
    """As a matrix of the paper's plant: the hull wet (W = 1: the paper's buoy never leaves the water,
    (32)) and the authors' plant switches off (a check that takes one on substitutes it before)."""
    return (x if isinstance(x, sp.MatrixBase) else sp.Matrix([x])).applyfunc(_paper)


@lru_cache(maxsize=None)
def placeholders() -> dict:
    """Printed placeholder symbols -> derived entries (inertias and damping)."""
    Mb, Db, Mu = terms.buoy_inertia(), terms.buoy_damping(), terms.uav_inertia()
    sub = {}
    for i in range(6):
        for j in range(6):
            sub[paper.Mb[(i + 1, j + 1)]] = Mb[i, j]
            sub[paper.Db[(i + 1, j + 1)]] = Db[i, j]
            sub[paper.Mu[(i + 1, j + 1)]] = Mu[i, j]
    m = build(False)
    qt = m.q_tilde
    sub.update({paper.xt_b_d: qt[0], paper.yt_b_d: qt[1], paper.zt_b_d: qt[2],
                paper.Upsilon_im: m.aux["Upsilon_im"]})
    return sub


def _pr(key: str, sub: dict | None = None) -> sp.Matrix:
    e = _m(paper.PRINTED[key].expr)
    return e.xreplace(sub) if sub else e


def checks() -> list[Check]:
    """Printed term vs derived term, one Check per equation."""
    m, ms = build(False), build(True)
    qd = sp.Matrix(m.rates)
    ph = placeholders()
    sph = terms.spherical_rates()
    B = spherical_basis(S.alpha, S.varphi)
    Ru = R1(S.phi_u, S.theta_u, S.psi_u)
    R2u = R2(S.phi_u, S.theta_u)
    coupled_res = m.residual("thrust", "buoyancy", "hydro")
    slack_rows = terms.uav_relative_rows()
    p_mom = m.M * qd
    ddt_p = sp.Matrix([sum(p_mom[i].diff(c) * cd for c, cd in zip(m.coords, m.rates)) for i in range(5)]) \
        + m.M[:5, :] * sp.Matrix(m.accels)
    xw, yw, zw = paper.xw, paper.yw, paper.zw
    uav_rot = slice(5, 8)
    slack_uav = ms.residual("torques", "tether")
    # (23): the paper's C_b eta_dot = 1/2 M_b_dot eta_dot, applied to the derived M_b
    Mb6 = terms.buoy_inertia()
    eta = (S.x_b, S.y_b, S.z_b, S.phi_b, S.theta_b, S.psi_b)
    eta_d = sp.Matrix(terms.BUOY_RATES)
    Mb_dot = sum((Mb6.diff(e) * ed for e, ed in zip(eta, eta_d)), sp.zeros(6, 6))
    cor_b = Mb_dot * eta_d - sp.Rational(1, 2) * sp.Matrix([(eta_d.T * Mb6.diff(e) * eta_d)[0] for e in eta])
    U_in, inv = terms.thrust_inverse()
    f_c = terms.thrust_world(S.u1, S.phi_u, S.theta_u, S.psi_u)
    round_trip = {U_in[0]: f_c[0], U_in[1]: f_c[1], U_in[2]: f_c[2], U_in[3]: S.psi_u}
    rt_printed = {paper.u_xc: f_c[0], paper.u_yc: f_c[1], paper.u_zc: f_c[2], paper.psi_c: S.psi_u}
    tilt0 = {S.phi_b: 0, S.theta_b: 0}
    s_a = sp.Symbol("s_a", real=True)
    z_u_bar = sp.asin(sp.solve(m.aux["r_u"][2].subs({P["l"]: paper.rbar, sp.sin(S.alpha): s_a}) - paper.zbar_u, s_a)[0])
    dc, cp = terms.decoupled_terms(), terms.coupled_terms()
    cp_sub = {terms.du_b: paper.du_b, terms.dv_b: paper.dv_b}
    phw, thw = water.tangent_angles(xw, yw, 0, 1)
    phase = water.phase(0, paper.V * S.t * sp.cos(paper.psi_V), paper.V * S.t * sp.sin(paper.psi_V))

    # (17)-(18): the buoy's Lagrange rows (Mb6 eta_dd + cor_b) in B_b: [R_1^T rows_r; R_2^-T rows_Xi]
    R1b, R2b = R1(S.phi_b, S.theta_b, S.psi_b), R2(S.phi_b, S.theta_b)
    ang_d = (S.phi_b_d, S.theta_b_d, S.psi_b_d)
    rb_d, Xi_d = sp.Matrix(terms.BUOY_RATES[:3]), sp.Matrix(ang_d)
    nu = sp.Matrix.vstack(R1b.T * rb_d, R2b * Xi_d)
    q6, q6d, q6dd = list(eta), list(terms.BUOY_RATES), [S.x_b_dd, S.y_b_dd, S.z_b_dd, S.phi_b_dd, S.theta_b_dd,
                                                         S.psi_b_dd]
    dnu = nu.jacobian(q6) * sp.Matrix(q6d) + nu.jacobian(q6d) * sp.Matrix(q6dd)
    nu_sub = {**dict(zip(paper.NU_B, nu)), **dict(zip(paper.DNU_B, dnu))}
    rows_b = Mb6 * sp.Matrix(q6dd) + cor_b
    body_rows = sp.Matrix.vstack(R1b.T * rows_b[:3, :], R2b.T.inv() * rows_b[3:, :])
    no_rot_added = {P["a44"]: 0, P["a55"]: 0, P["a66"]: 0}
    # (D16) tau_6-11 and (22) tau_2,b: generalized forces on the Euler angles, and as moments
    tau_rot = m.tau("torques", "buoyancy", "tether")[5:11, :]
    as_moments = sp.Matrix.vstack(R2u.T.inv() * tau_rot[:3, :], R1b * R2b.T.inv() * tau_rot[3:, :])
    # (56) for a turning buoy: du_b, dv_b the rates of [u_b, v_b] = R_z^T r_b_dot, so
    # r_b_ddot = R_z [du_b - psi_b_dot v_b, dv_b + psi_b_dot u_b]
    cps, sps = sp.cos(S.psi_b), sp.sin(S.psi_b)
    ax, ay = terms.du_b - S.psi_b_d * paper.v_b, terms.dv_b + S.psi_b_d * paper.u_b
    rows_t = terms.uav_relative_rows(True).subs({S.r_d: 0, S.r_dd: 0}).subs(
        {S.x_b_dd: cps * ax - sps * ay, S.y_b_dd: sps * ax + cps * ay})
    X_t, U_t = [terms.du_b, S.alpha_dd, S.varphi_dd], [terms.u_r, terms.u_alpha, terms.u_varphi]
    M_t = rows_t.jacobian(X_t)
    cp_turn = {"M": M_t, "H": M_t * sp.Matrix(X_t) + rows_t.jacobian([S.T]) * S.T
               + rows_t.jacobian(U_t) * sp.Matrix(U_t) - rows_t}

    # (4), (6), (8): the slack model's r_rel = r_u - r_b
    r_rel = ms.aux["r_u"] - sp.Matrix([S.x_b, S.y_b, S.z_b])
    rrel = dict(zip(paper.RREL, r_rel))
    # (19)-(20): the hull's damping in B_b, each axis's C_S from its own Reynolds number (the switch on)
    on = {P["skin_friction_per_axis"]: 1, P["skin_friction_rotational"]: 1}
    nu_r, D1b, D2b = m.aux["nu_rel"], m.aux["D1b"].subs(on), m.aux["D2b"].subs(on)
    sub_19 = {**dict(zip(paper.C_S, [ittc(nu_r[i]) for i in range(3)])), paper.A_wt: wetted_area(m.aux["h_im"]),
              **dict(zip(paper.NUT, nu_r)),
              **{paper.D_S_ROT[k]: D2b[k, k] - radiation(k + 4) for k in range(3)}}
    # (21): the buoy's own Lagrange rows (Section 2.5's energies) and forces, in W
    ib = [m.index(n) for n in ("x_b", "y_b", "z_b", "phi_b", "theta_b", "psi_b")]
    f_b = (m.tau("hydro", "buoyancy")).extract(ib, [0]) + sp.Matrix.vstack(
        S.T * B[:, 0], m.forces["tether"].extract(ib[3:], [0]))
    sub_21 = {**ph, **dict(zip(paper.CB_ETA, cor_b))}
    # (35)-(39): Euler-Lagrange of L = K - U with D q~ and every force but the added mass in a current
    tau_35 = m.tau("thrust", "torques", "uav_drag", "buoyancy", "tether")
    el_35 = paper.euler_lagrange_35(m.K - m.U, m.coords, m.rates, m.accels, m.D * m.q_tilde, tau_35)
    one_wave = {s: 0 for s in S.A_w[1:]}
    # (33), (48): the buoy's horizontal velocity in W as [u_b, v_b]
    u_w, v_w = paper.u_b, paper.v_b
    V = sp.sqrt(u_w ** 2 + v_w ** 2)
    # (49): r_u_ddot of the slack model
    a_u = ms.aux["v_u"].jacobian(ms.coords) * sp.Matrix(ms.rates) + ms.aux["v_u"].jacobian(ms.rates) \
        * sp.Matrix(ms.accels)
    # (59): the PID form of (58) with its gain map k'_P = 1 + k'_1 k'_2 + gamma', k'_I = gamma' k'_1,
    # k'_D = k'_1 + k'_2 (the u_b row: k'_1 = 0, e'_1,1 dot read as e'_2,1 = u_b - u_b_bar, NOTATION)
    k1, k2, gm = (0, paper.K1[1], paper.K1[2]), paper.K2, paper.GAM
    kP = [0] + [1 + k1[i] * k2[i] + gm[i] for i in (1, 2)]
    kI = [gm[0]] + [gm[i] * k1[i] for i in (1, 2)]
    kD = [k1[i] + k2[i] for i in range(3)]
    ed = [paper.E1[0], paper.ED[1], paper.ED[2]]
    pid_58 = sp.Matrix([paper.ZH[i] + paper.XDD[i] - kP[i] * paper.E1[i] - kI[i] * paper.EI[i] - kD[i] * ed[i]
                        for i in range(3)])

    C = Check
    tfs = {"(62)": lambda e: e.xreplace(rt_printed), "(66)": lambda e: e.subs(tilt0),
           "(17)-(18)": lambda e: e.xreplace(nu_sub), "(56) H_cp turning buoy": lambda e: e.xreplace(ph)}
    out = [
        C("(1)", _pr("(1)"), Ru),
        C("(2)", _pr("(2)"), R2u),
        C("(3)", _pr("(3)"), Rz(S.psi_u)),
        C("(5)", _pr("(5)"), B),
        C("(C4)-(C5)", _m(paper.PRINTED["(C5)"].expr * paper.PRINTED["(C4)"].expr), B, "R_S2C = R_varphi R_alpha"),
        C("(7)", _pr("(7)"), S.r * B[:, 0]),
        C("(9)", _pr("(9)"), sp.Matrix([S.x_b, S.y_b, S.z_b]) + S.r * B[:, 0]),
        C("(C9)", _pr("(C9)"), m.aux["r_u"]),
        C("(C7a)", _pr("(C7a)"), B.T * (S.r * B[:, 0])),
        C("(10a)", _pr("(10a)").xreplace(dict(zip(paper.RD_W, sph["C7b"]))), ms.aux["v_u"],
          "r_dot = (C7b) derived; the slack model's r_u_dot"),
        C("(C11)", _pr("(C11)").xreplace(dict(zip(paper.RD_W, sph["C7b"]))), ms.aux["v_u"], "as (10a)"),
        C("(10b)", _pr("(10b)").xreplace(dict(zip(paper.RDD_W, sph["C7c"]))),
          ms.aux["v_u"].jacobian(ms.coords) * sp.Matrix(ms.rates) + ms.aux["v_u"].jacobian(ms.rates)
          * sp.Matrix(ms.accels), "r_ddot = (C7c) derived; d/dt of the slack model's r_u_dot"),
        C("(24)", _pr("(24)"), m.aux["f_c"]),
        C("(26)", _pr("(26)"), B.T * m.aux["f_c"]),
        C("(D17)", _pr("(D17)"), sp.Matrix([sum(m.U.diff(v).diff(c) * cd for c, cd in zip(m.coords, m.rates))
                                            for v in m.rates])),
        C("(C6)", _pr("(C6)"), sph["C6"]),
        C("(C7b)", _pr("(C7b)"), sph["C7b"]),
        C("(C7c)", _pr("(C7c)"), sph["C7c"]),
        C("(C8)", _pr("(C8)"), B.T * Ru * sp.Matrix([0, 0, S.u1])),
        C("(C10)", _pr("(C10)"), m.aux["r_u"]),
        C("(C12)", _pr("(C12)"), m.aux["v_u"]),
        C("(25)", _pr("(25)"), m.aux["f_c"]),
        C("(A1)", _pr("(A1)"), terms.buoy_inertia()),
        C("(A2)", _pr("(A2)"), terms.buoy_damping().subs(P["rho_w"], 0), "radiation damping only (no skin friction)"),
        C("(B3)", _pr("(B3)"), terms.uav_inertia()),
        C("(D13)", _pr("(D13)", ph), _m(m.K), "placeholders M_b, M_u derived"),
        C("(38)", _pr("(38)"), _m(m.U)),
        C("(40)", _pr("(40)", ph), m.M[:5, :5], "placeholders M_b derived"),
        C("(41)", (_pr("(41)") * qd[:5, :]).subs(BUOY_ANGLE_RATES), (m.C * qd)[:5, :].subs(BUOY_ANGLE_RATES),
          "as C q_dot, buoy angle rates zero"),
        C("(41) with psi_b rates", _pr("(41)") * qd[:5, :], (m.C * qd)[:5, :].subs(STILL_BUOY_TILT),
          "as C q_dot, phi_b_dot = theta_b_dot = 0, psi_b_dot free"),
        C("(42)", _pr("(42)", ph), m.D[:5, :5], "placeholders D_b derived"),
        C("(43)", _pr("(43)"), m.G[:5, :]),
        C("(44)", _pr("(44)"), m.forces["thrust"][:5, :], "the thrust only (the paper's simplification)"),
        C("(44) all forces", _pr("(44)", ph), m.tau("thrust", "buoyancy", "tether")[:5, :],
          "every generalized force on rows 1-5 but the damping D q_tilde of (42)"),
        *[C(f"(45{c})", _pr(f"(45{c})", ph), _m(coupled_res[i]).subs(BUOY_ANGLE_RATES),
            "buoy angle rates zero, placeholders derived") for i, c in enumerate("abcde")],
        *[C(f"(45{c}) buoy angle rates", _pr(f"(45{c})", ph), _m(coupled_res[i]),
            "phi_b, theta_b, psi_b rates free, placeholders derived") for i, c in enumerate("abcd")],
        C("(50)", _pr("(50)"), slack_rows, "slack model rows r, alpha, varphi/c_alpha"),
        C("(55)", _pr("(55)"), slack_rows.subs({S.r_d: 0, S.r_dd: 0}), "slack rows with r_dot = r_ddot = 0"),
        C("(51) M_dc", _pr("(51) M_dc"), dc["M"]),
        C("(51) b_dc", _pr("(51) b_dc"), dc["b"]),
        C("(51) Phi_dc", _pr("(51) Phi_dc"), dc["Phi"]),
        C("(51) H_dc1", _pr("(51) H_dc1"), dc["H"][0:1, :]),
        C("(56) M_cp", _pr("(56) M_cp"), cp["M"]),
        C("(56) H_cp", _pr("(56) H_cp"), cp["H"].xreplace(cp_sub)),
        C("(56) b_cp", _pr("(56) b_cp"), cp["b"]),
        C("(56) H_cp turning buoy", _pr("(56) H_cp"), cp_turn["H"].xreplace(cp_sub),
          "du_b, dv_b the rates of the yaw-frame velocity u_b, v_b (psi_b_dot free)"),
        C("(56) M_cp turning buoy", _pr("(56) M_cp"), cp_turn["M"], "as above"),
        C("(17)-(18)", _pr("(17)-(18)").xreplace(nu_sub), body_rows,
          "Lagrange rows of the buoy's kinetic energy in B_b: [R_1^T rows_r; R_2^-T rows_Xi]"),
        C("(17)-(18) no rotational added mass", _pr("(17)-(18)").xreplace(nu_sub).subs(no_rot_added),
          body_rows.subs(no_rot_added), "as (17) with a44 = a55 = a66 = 0"),
        C("(22) tau_2b", _pr("(22) tau_2b", ph), as_moments[3:, :],
          "R_1,b R_2,b^-T times the Lagrange force rows: a moment in W, hinge offset r_GH,b"),
        C("(D16) tau_6-11", _pr("(D16) tau_6-11", ph), tau_rot,
          "generalized forces on phi_u..psi_u, phi_b..psi_b (hinge offsets r_GH,u, r_GH,b)"),
        C("(D16) tau_6-11 as moments", _pr("(D16) tau_6-11", ph), as_moments,
          "R_2,u^-T, R_1,b R_2,b^-T times the Lagrange rows: the moments (27), (21) use"),
        C("(D14)", _pr("(D14)", ph), ddt_p.subs(BUOY_ANGLE_RATES), "buoy angle rates zero"),
        C("(D15)", _pr("(D15)"), sp.Matrix([m.K.diff(S.alpha), m.K.diff(S.varphi)]).subs(BUOY_ANGLE_RATES),
          "buoy angle rates zero"),
        C("(D16)", _pr("(D16)", ph), m.tau("thrust", "buoyancy")[:5, :]),
        C("(D18)", _pr("(D18)"), m.G),
        C("(22)", _pr("(22)", ph), S.T * B[:, 0] + sp.Matrix([0, 0, P["rho_w"] * P["g"] * m.aux["Upsilon_im"]])),
        C("(23)", sp.Rational(1, 2) * Mb_dot * eta_d, cor_b, "the printed definition applied to the derived M_b",
          args=(Mb6, eta, tuple(eta_d))),
        C("(27) M_2u", _pr("(27) M_2u"), R2u.T.inv() * m.M[uav_rot, uav_rot], "R_2^-T times the Lagrange rows"),
        C("(27) C_2u", _pr("(27) C_2u"), R2u.T.inv() * (m.C * qd)[uav_rot, :], "R_2^-T times the Lagrange rows"),
        C("(28)", _pr("(28)"), -(R2u.T.inv() * slack_uav[uav_rot, :]).subs(
            {s: 0 for s in ms.accels + ms.rates}), "R_2^-T times the Lagrange force rows"),
        C("(46)", _pr("(46)"), _m(z_u_bar), "z_u = z_b + r s_alpha solved for s_alpha"),
        C("(62)", _pr("(62)").xreplace(rt_printed), inv.xreplace(round_trip), "round trip through (61)"),
        C("(62) intended", _pr("(62) intended").xreplace(rt_printed), inv.xreplace(round_trip),
          "round trip through (61)"),
        C("(66)", _pr("(66)").subs(tilt0), terms.tension_estimates(),
          "flat buoy (phi_b = theta_b = 0), still water"),
        C("(11)", _pr("(11)"), _m(water.zeta(xw, yw, 1))),
        C("(12)", _pr("(12)"), water.orbital_velocity(xw, yw, zw, 1), "grad of the velocity potential"),
        C("(13)", _pr("(13)"), sp.Matrix([phw, thw]), "exact tangent at psi = 0"),
        C("(15)", _pr("(15)"), water.stokes_drift(zw, 1)[:2, :], "phase-averaged (xi . grad) u"),
        C("(16)", _pr("(16)"), water.current(zw, 0)[:2, :]),
        C("(31)", _pr("(31)"), _m(sp.solve(S.T * sp.sin(S.alpha) - P["m_b"] * P["g"], S.T)[0]),
          "buoy vertical balance with zero immersed volume"),
        C("(34)", _pr("(34)"), _m(phase.diff(S.t)), "phase rate seen from the moving buoy"),
        C("(4)", _pr("(4)").xreplace(rrel), sp.Matrix([S.r, S.alpha, S.varphi]),
          "r_rel = r_u - r_b of the slack model (r > 0, |alpha| < pi/2)"),
        C("(6)", _pr("(6)"), r_rel, "the slack model's r_u - r_b"),
        C("(8)", _pr("(8)").xreplace(rrel), sp.Matrix([S.r, 0, 0]), "r_rel = r_u - r_b of the slack model"),
        C("(14)", _pr("(14)"), water.current(zw, 1)),
        C("(19)-(20)", _pr("(19)-(20)").xreplace(sub_19), sp.diag(D1b, D2b),
          "C_S,i the ITTC line of axis i's Reynolds number (skin_friction_per_axis = 1; MODEL.md), A_wt, nu~ "
          "and D_S,4-6 derived"),
        C("(21)", _pr("(21)", sub_21), rows_b + sp.Matrix([0, 0, P["m_b"] * P["g"], 0, 0, 0]) - f_b,
          "the buoy's Lagrange rows and forces; C_b eta_dot, M_b, D_b derived", sub=sub_21),
        C("(29)", _pr("(29)"), m.aux["D_u1"], "r_u_dot of the taut model"),
        C("(33)", _pr("(33)"), sp.Matrix([V, sp.atan2(v_w, u_w)]),
          "u_b, v_b the W components of r_b_dot (NOTATION), u_b > 0 (arctan's branch)"),
        C("(35)-(39)", el_35, m.residual("thrust", "torques", "uav_drag", "buoyancy", "tether") + m.D * m.q_tilde,
          "(35) applied to the derived L = K - U, D q~ and tau vs (39)'s M, C, G of the model"),
        C("(36)", _pr("(36)"), m.q_tilde.xreplace(one_wave), "one wave component"),
        C("(37)", _pr("(37)", ph), _m(m.K), "placeholders M_u, M_b derived"),
        C("(48)", _pr("(48)"), sp.Matrix([(sp.cos(S.varphi) * u_w + sp.sin(S.varphi) * v_w) / V,
                                          (-sp.sin(S.varphi) * u_w + sp.cos(S.varphi) * v_w) / V]),
          "direction of r_b_dot from the tether's azimuth; u_b, v_b as (33)"),
        C("(49)", _pr("(49)").xreplace(dict(zip(paper.RUDD, a_u))), P["m_u"] * sph["C7c"],
          "r_u_ddot of the slack model; r_ddot on (e_r, e_alpha, e_varphi) derived (C7c)"),
        C("(59)", _pr("(59)"), pid_58, "(58)'s PID form with its gain map; zero initial errors"),
        C("(60)", _pr("(60)"), B * sp.Matrix([paper.u_rc, paper.u_alc, paper.u_vpc])),
        C("(61)", _pr("(61)"), terms.thrust_world(paper.u1c, paper.phi_c, paper.theta_c, paper.psi_c)),
        C("(67)", _pr("(67)"), sp.Matrix(water.tangent_angles(S.x_b, S.y_b, S.psi_b, 1)),
          "the plant's tilt: the body z-axis on the surface normal at heading psi_b"),
    ]
    for c in out:
        c.tf = tfs.get(c.key, lambda e: e.xreplace(ph))
    return out


def _domain(s: sp.Symbol, rng: np.random.Generator) -> float:
    """A random valid value for a symbol, by its name."""
    n = s.name
    table = {"alpha": (-1.2, 1.2), "Re_min": (1e5, 1e6), "nu_w": (1e-6, 2e-6), "l_b": (0.5, 1.5),
             "h_b": (0.2, 0.4), "zbar_u": (-0.4, 0.4), "z_b": (-0.1, 0.1), "t": (0, 10), "V": (0.5, 3)}
    if n in table:
        return rng.uniform(*table[n])
    if n in ("varphi", "psi_b", "psi_u", "psi_1", "psi_V", "psi_c") or n.startswith(("psi_w", "sigma_")):
        return rng.uniform(-np.pi, np.pi)
    if n.startswith(("phi_", "theta_")) and not n.endswith(("_d", "_dd")):
        return rng.uniform(-0.6, 0.6)
    if n.startswith("A_"):
        return rng.uniform(0.05, 0.5)
    if s.is_positive or n in ("u1", "T", "r", "rbar", "u_b") or n.startswith(("omega_", "M_b_", "M_u_")):
        return rng.uniform(0.5, 2.0)
    return rng.uniform(-1.0, 1.0)


@lru_cache(maxsize=512)
def _compiled(M: sp.ImmutableMatrix) -> tuple[tuple[sp.Symbol, ...], object]:
    """A matrix as an mpmath function of its free symbols (sorted by name); each term is compiled once."""
    syms = tuple(sorted(M.free_symbols, key=lambda s: s.name))
    return syms, sp.lambdify(syms, M, modules="mpmath", cse=True)


def entry_differences(a: sp.Matrix, b: sp.Matrix, seed: int = 0, add: sp.Matrix | None = None) -> list[float] | None:
    """Per entry, max over N_POINTS random points of |a (+ add) - b| / max(1, |a (+ add)|, |b|), 30 digits
    (None: shapes differ)."""
    mats = [a, b] + ([add] if add is not None else [])
    if any(m.shape != a.shape for m in mats):
        return None
    syms = sorted(set().union(*(m.free_symbols for m in mats)), key=lambda s: s.name)
    fs = [_compiled(sp.ImmutableMatrix(m)) for m in mats]
    rng = np.random.default_rng(seed)
    worst = [0.0] * len(a)
    with mpmath.workdps(DPS):
        for _ in range(N_POINTS):
            point = {s: mpmath.mpf(_domain(s, rng)) for s in syms}
            A, Bv, *D = (mpmath.matrix(f(*[point[s] for s in ss])) for ss, f in fs)
            if D:
                A = A + D[0]
            for k, (x, y) in enumerate(zip(A, Bv)):
                worst[k] = max(worst[k], float(abs(x - y) / max(1, abs(x), abs(y))))
    return worst


def max_relative_difference(a: sp.Matrix, b: sp.Matrix, seed: int = 0) -> float:
    """max over N_POINTS random points of |a - b| / max(1, |a|, |b|), 30 digits."""
    d = entry_differences(a, b, seed)
    return float("inf") if d is None else max(d, default=0.0)


def agrees(c: Check) -> bool:
    return max_relative_difference(_m(c.printed), _m(c.derived)) < mpmath.mpf(10) ** (-(DPS - 8))


def correction(c: Check) -> sp.Matrix:
    """The erratum's correction of a check, transformed as its printed term was."""
    d = paper.ERRATA[c.key].delta(*c.args)
    return _m(c.tf(d) if c.tf else d)


SYMBOLIC_OPS = 400      # try a symbolic proof of entries up to this size (keeps verify < 2 min)


def _symbolic_zero(e: sp.Expr) -> bool:
    if sp.count_ops(e) > 8 * SYMBOLIC_OPS:      # too large to expand cheaply: random points only
        return False
    e = sp.expand(e)
    if e == 0:
        return True
    if sp.count_ops(e) > SYMBOLIC_OPS:
        return False
    return sp.expand(sp.trigsimp(sp.expand_trig(e))) == 0 or sp.simplify(e) == 0


def prove(c: Check, delta: sp.Matrix | None = None, symbolic: bool = True) -> tuple[bool, str]:
    """printed + correction = derived: at N_POINTS random points (30 digits), and (``symbolic``)
    symbolically entry by entry where SymPy manages. Returns (proved, how); the symbolic attempt
    only adds to how, the verdict is the random points'."""
    delta = correction(c) if delta is None else delta
    a, b = _m(c.printed), _m(c.derived)
    if delta.shape != a.shape:
        return False, f"correction has shape {delta.shape}, printed {a.shape}"
    worst = max(entry_differences(a, b, add=delta), default=0.0)
    if not worst < mpmath.mpf(10) ** (-(DPS - 8)):
        return False, f"printed + correction - derived up to {worst:.2g} (relative)"
    sym = symbolic and all(_symbolic_zero(x + d - y) for x, d, y in zip(a, delta, b))
    how = "symbolically and " if sym else ""
    return True, f"{how}at {N_POINTS} random points to {worst:.0e} (30 digits)"


def parts_are_live(c: Check) -> list[str]:
    """Parts of an erratum whose correction vanishes (a judgement with nothing behind it)."""
    dead = []
    for p in paper.ERRATA[c.key].parts:
        d = _m(p.delta(*c.args) if callable(p.delta) else p.delta)
        d = _m(c.tf(d) if c.tf else d)
        if max_relative_difference(d, sp.zeros(*d.shape)) < 1e-20:
            dead.append(p.what)
    return dead


MAX_TEX = 1200


def _tex(e: sp.Expr) -> str:
    """LaTeX with dotted rates; long expressions are summarised by their size."""
    tex = sp.latex(e, symbol_names=dotted_names(e))
    return f"${tex}$" if len(tex) <= MAX_TEX else f"_({sp.count_ops(e)} operations, not shown)_"


@lru_cache(maxsize=None)
def _show(e: sp.Expr) -> sp.Expr:
    """Expanded when small; trig-simplified when also free of roots, inverse functions and Min/Max
    (remembered: the checks show some entries more than once)."""
    if sp.count_ops(e) > 300:
        return e
    e = sp.expand(e)
    hard = e.find(lambda a: isinstance(a, (sp.asin, sp.atan, sp.Min, sp.Max, sp.Abs))
                  or (a.is_Pow and not a.exp.is_Integer))
    return sp.trigsimp(e) if sp.count_ops(e) < 80 and not hard else e


def _entries(M: sp.Matrix):
    for i in range(M.rows):
        for j in range(M.cols):
            yield (f"entry ({i + 1},{j + 1})" if M.cols > 1 else f"row {i + 1}"), i, j


def erratum(c: Check) -> str:
    """Markdown for one differing term: its correction (proved) and the differing entries."""
    a, b = _m(c.printed), _m(c.derived)
    e = paper.ERRATA[c.key]
    lines = [f"## {c.key}", ""]
    for p in e.parts:
        lines.append(f"- **{p.kind.capitalize()}:** {p.what}")
    lines.append(f"- **Effect on the simulation:** {e.effect}")
    if c.where:
        lines.append(f"- **Compared:** {c.where}")
    lines.append(f"- **Correction proved:** printed + correction = derived, {c.proof}")
    for p in e.parts:
        if callable(p.delta):
            lines.append(f"- correction ({p.kind}): `paper.{p.delta.__name__}` applied to the derived M_b")
            continue
        d = _m(c.tf(p.delta) if c.tf else p.delta)
        for entry, i, j in _entries(d):
            if d[i, j] != 0:
                lines.append(f"- correction ({p.kind}), {entry}: {_tex(_show(d[i, j]))}")
    diff = entry_differences(a, b)
    for entry, i, j in _entries(a):
        if diff[i * a.cols + j] < 1e-20:
            continue
        lines += [f"- {entry}: printed {_tex(_show(a[i, j]))}",
                  f"  - derived {_tex(_show(b[i, j]))}"]
    return "\n".join(lines) + "\n"


HEADER = """# Errata of the paper's printed equations

Written by `python -m derivation.verify` (`make verify`) from the derivation in
`derivation/`; do not edit by hand. Each printed term (transcribed in
`derivation/paper.py`) is compared with the term derived from the system's
energies at random points with 30 digits. Each term that differs carries its correction in
`paper.ERRATA`, in the paper's notation, and verify proves printed + correction = derived
(at the same points, and symbolically where SymPy can). Placeholder entries M_b,ij, D_b,ij,
M_u,ij in the printed coupled equations are replaced by the derived ones, so each equation is
judged on its own. Kinds: *modelling* (the mechanics is wrong), *typesetting* (a sign, symbol,
dot or bracket slipped in an otherwise right term); notation slips that change no value are
listed apart. Every numbered equation of the paper is checked: the control laws (57)-(58),
(63)-(65), the references (47) and the constraints (30), (32) against what the runtime computes
(`derivation/verify_runtime.py`), Section 4.1's gains against the authors' code (last section).

"""


def summary(bad: list[Check], gains: dict | None = None) -> str:
    rows = ["## Summary", "", "| equation | kind | what is wrong | effect on the simulation |", "|---|---|---|---|"]
    for c in bad:
        e = paper.ERRATA[c.key]
        what = "; ".join(p.what for p in e.parts).replace("|", "/")
        rows.append(f"| {c.key} | {e.kinds} | {what} | {e.effect} |")
    if gains is not None:
        rows.append(f"| {GAIN_KEY} | modelling (a parameter) | {GAIN_WHAT} | {gain_effect(gains)} |")
    rows += ["", "## Notation slips (no value changes)", "", "| equation | slip |", "|---|---|"]
    rows += [f"| {k} | {t} |" for k, t in paper.NOTATION]
    return "\n".join(rows) + "\n\n"


# --------------------------------------------------------------------------
# Section 4.1's gains: (57) driven by (58) leaves each angle error on the PID error equation
# e_ddd + k_D e_dd + k_P e_d + k_I e = 0 (e_d = d/dt); its roots for the printed and the coded gains
# --------------------------------------------------------------------------
GAIN_KEY = "Section 4.1 gains"


def closed_loop_58() -> sp.Matrix:
    """(57) driven by (58), T_hat = T, no disturbance: X'_1 ddot - nu (zero: the law cancels the model)."""
    e57 = paper.PRINTED["(57)"].expr
    nu = sp.Matrix([-paper.KP_V[i] * paper.E1[i] - paper.KI_V[i] * paper.EI[i] - paper.KD_V[i] * paper.ED[i]
                    + paper.XDD[i] for i in range(3)])
    return e57[:, 3] * paper.T_hat + e57[:, 4] + e57[:, :3] * paper.PRINTED["(58)"].expr - nu


def error_roots(kP: float, kI: float, kD: float) -> tuple[np.ndarray, float]:
    """Roots of s^3 + k_D s^2 + k_P s + k_I and the damping ratio of its complex pair (1 if none)."""
    roots = np.roots([1.0, kD, kP, kI])
    cplx = roots[np.abs(roots.imag) > 1e-12]
    zeta = float(-cplx[0].real / abs(cplx[0])) if len(cplx) else 1.0
    return roots, zeta


def gain_erratum() -> tuple[dict, str]:
    """Prove printed + correction = the authors' coded gains; the error dynamics of both sets."""
    pr, corr, coded = paper.gains_section_4_1(), paper.GAINS_CORRECTION, paper.GAINS_AUTHORS_CODE
    fixed = {k: tuple(a + d for a, d in zip(pr[k], corr[k])) for k in corr}
    if set(fixed) != set(coded) or any(not np.allclose(fixed[k], coded[k]) for k in coded):
        raise SystemExit(f"verify: {GAIN_KEY}: printed + correction {fixed} is not the coded {coded}")
    if not all(any(corr[k]) for k in corr):
        raise SystemExit(f"verify: {GAIN_KEY}: a correction that corrects nothing")
    loop = max_relative_difference(closed_loop_58(), sp.zeros(3, 1))
    if not loop < 1e-20:
        raise SystemExit(f"verify: {GAIN_KEY}: (57) with (58) does not close on the error equation ({loop:.2g})")
    res = {}
    for name, g in (("printed", pr), ("coded", {**pr, **coded})):
        for law, (kp, ki, kd) in (("(53)", ("kP", "kI", "kD")), ("(58)", ("kP_v", "kI_v", "kD_v"))):
            res[(name, law)] = ((g[kp][1], g[ki][1], g[kd][1]), *error_roots(g[kp][1], g[ki][1], g[kd][1]))
    return res, f"(57) with (58) closes on the error equation at {N_POINTS} random points to {loop:.0e} (30 digits)"


def _roots_text(roots: np.ndarray) -> str:
    def one(z):
        return f"{z.real:.2f}" + (f" {'+' if z.imag > 0 else '-'} {abs(z.imag):.2f} j" if abs(z.imag) > 1e-12 else "")
    return ", ".join(one(z) for z in sorted(roots, key=lambda z: (z.real, z.imag)))


GAIN_WHAT = ("alpha, varphi k_I and k_D exchanged: printed k_I 5.6, k_D 1.6 (k'_I 5.6, k'_D 1.6), coded k_I 1.6, "
             "k_D 5.6 in both laws")


def gain_effect(res: dict) -> str:
    zp, zc = res[("printed", "(58)")][2], res[("coded", "(58)")][2]
    return (f"the printed set's error pair is damped {zp:.2f} against {zc:.2f} coded; with every printed gain the "
            "`paper` preset's C1 stops at 11.5 s, the UAV at the sea surface (FIDELITY.md, from a run); "
            "`--set controller.gains=paper_corrected` runs the corrected set (control.laws.PAPER_CORRECTED; "
            "closed-loop runs of both sets: docs/erratum_gains.md)")


def gain_section(res: dict, proof: str) -> str:
    corr = paper.GAINS_CORRECTION
    lines = [f"## {GAIN_KEY}", "", f"- **Modelling (a parameter):** {GAIN_WHAT}",
             f"- **Effect on the simulation:** {gain_effect(res)}",
             "- **Evidence:** the authors' 3-D parameter file (AUBVRL/3D-Tethered-UAV-buoy, `src/init_ML_UAV_3D_2.m`) "
             "sets the alpha and varphi gains k_P 9.6, k_D 5.6, k_I 1.6; their 2-D predecessor "
             "(AUBVRL/Marine-Locomotive-UAV, `src/Marine_LocoMotive_UAV_est_git_parameters.m`) the same three for its "
             "alpha loop. Every other outer-loop gain both print agrees (r: 45 / 9 / 19.5; u_b: 25 / 12).",
             f"- **Correction proved:** printed + correction = coded ({', '.join(sorted(corr))}); {proof}",
             "- correction: " + "; ".join(f"{k} {corr[k][1]:+g} on alpha, varphi" for k in sorted(corr)),
             "- **Error dynamics** with the model cancelled by the law: e_ddd + k_D e_dd + k_P e_d + k_I e = 0 "
             "(both Routh-stable: k_D k_P > k_I)", "",
             "| gains | law | k_P, k_I, k_D | roots | damping ratio of the pair |", "|---|---|---|---|---:|"]
    for (name, law), (k, roots, zeta) in res.items():
        lines.append(f"| {name} | {law} | {k[0]:g}, {k[1]:g}, {k[2]:g} | {_roots_text(roots)} | {zeta:.2f} |")
    return "\n".join(lines) + "\n"


def run(errata: Path | None = None, out=sys.stdout, built: list[Check] | None = None
        ) -> tuple[list[Check], list[Check]]:
    """Print one line per equation; prove the corrections; write the errata file. ``built``: the
    result of ``checks()`` if already made (the tests share one).

    Returns (agreeing, differing)."""
    good, bad, unproved, dead = [], [], [], []
    for c in (checks() if built is None else built):
        ok = agrees(c)
        c.judgement = JUDGEMENTS.get(c.key, "")
        (good if ok else bad).append(c)
        note = c.where
        if not ok and c.key in paper.ERRATA:
            proved, c.proof = prove(c)
            if not proved:
                unproved.append(f"{c.key}: {c.proof}")
            dead += [f"{c.key}: {w}" for w in parts_are_live(c)]
            note = f"{c.where}; " if c.where else ""
            note += f"correction {'proved ' + c.proof.split(' to ')[0] if proved else 'FAILS'}"
        print(f"{c.key:<24} {'agrees' if ok else 'DIFFERS'}  {note}", file=out)
    failed = []
    for c in verify_runtime.checks():
        worst = verify_runtime.max_relative_difference(c)
        ok = worst < verify_runtime.TOL
        (good if ok else failed).append(c)
        print(f"{c.key:<24} {'agrees' if ok else 'DIFFERS'}  {c.where} ({verify_runtime.N_POINTS} points, "
              f"{worst:.0e})", file=out)
    gains, gain_proof = gain_erratum()
    print(f"{GAIN_KEY:<24} DIFFERS  correction proved: printed + correction = the authors' code; "
          f"damping {gains[('printed', '(58)')][2]:.2f} printed, {gains[('coded', '(58)')][2]:.2f} coded", file=out)
    unjudged = [c.key for c in bad if not c.judgement]
    stale = sorted(set(JUDGEMENTS) - {c.key for c in bad})
    if errata is not None:
        errata.parent.mkdir(parents=True, exist_ok=True)
        errata.write_text(HEADER + summary([c for c in bad if c.key in paper.ERRATA], gains)
                          + "\n".join(erratum(c) for c in bad if c.key in paper.ERRATA) + "\n"
                          + gain_section(gains, gain_proof))
    if unjudged or stale or unproved or dead or failed:
        raise SystemExit(f"verify: differing without correction: {unjudged}; corrected but agreeing: {stale}; "
                         f"correction not proved: {unproved}; parts that correct nothing: {dead}; "
                         f"runtime differs from the printed term: {[c.key for c in failed]}")
    print(f"{len(good)} agree, {len(bad) + 1} differ, {len(bad) + 1} corrections proved "
          f"({len(bad)} equations and Section 4.1's gains)", file=out)
    missing = unchecked([c.key for c in good + bad])
    print(f"not checked ({len(missing)} of {len(PAPER_EQUATIONS)} numbered equations): "
          f"{', '.join(missing) if missing else 'none'}", file=out)
    return good, bad


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--errata", type=Path, default=None, help="write the errata markdown here")
    args = ap.parse_args()
    t0 = time.perf_counter()
    run(args.errata)
    print(f"({time.perf_counter() - t0:.1f} s)")


if __name__ == "__main__":
    main()
