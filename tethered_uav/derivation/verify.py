"""Compare every printed equation of the paper with the derivation; write ERRATA.md.

A printed term agrees when printed - derived vanishes at N_POINTS random points evaluated
with 30 significant digits (after the placeholder entries M_b,ij, D_b,ij, M_u,ij of the
printed coupled equations are replaced by the derived ones, so each equation is judged on
its own). Run: ``python -m derivation.verify [--errata generated/ERRATA.md]``.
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

from . import paper, terms, water
from . import symbols as S
from .equations import dotted_names
from .model import build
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


# One-line judgements of the terms that differ. verify() fails loudly if a term differs
# without one, or if a judged term agrees: the table can only describe what it finds.
JUDGEMENTS = {
    "(A1)": "wrong symbol/sign: M_b,23 has +a11 where R_1 gives -a11 (cf. M_b,13); and the rotational "
            "block is not the Euler-rate inertia R_2^T M'_2 R_2 of the kinetic energy (it matches "
            "R_2^-1 M'_2 R_2^-T in entries 44, 55, 45, 46, 56 and neither in 66).",
    "(A2)": "sign: D_b,23 has +b11 where R_1 gives -b11; the rotational block has the same error as (A1).",
    "(B3)": "the rotational block is not R_2^T J_u R_2 (the congruence the kinetic energy requires); "
            "entries 44, 55, 45, 46, 56 match R_2^-1 J_u R_2^-T, entry 66 neither.",
    "(C6)": "wrong symbol: d(e_varphi)/dt has s_alpha*alpha_dot on e_alpha, the derivative gives s_alpha*varphi_dot.",
    "(C7c)": "wrong symbol: the e_varphi component starts r*varphi_dot*c_alpha, the derivative gives r*varphi_ddot*c_alpha.",
    "(41) with psi_b rates": "a modelling choice the paper did not state: (41) also drops the psi_b_dot terms of "
            "M_b_dot (the paper only neglects phi_b_dot, theta_b_dot), which are large while the buoy turns.",
    "(44)": "missing factor: the generalized force on varphi is l*c_alpha*u_varphi (virtual work), printed l*u_varphi; "
            "inconsistent with (50), (55) and b_dc.",
    "(45e)": "missing factor 2 on the alpha_dot*varphi_dot term, a spurious gravity term m_u*g*l*c_alpha "
             "(G_5 = 0 by (43), (D18)), and the input l*u_varphi should be l*c_alpha*u_varphi.",
    "(50)": "missing factor: the alpha and varphi equations need r*u_alpha and r*u_varphi (cf. b_dc = diag(1, r, r) "
            "of (51) and (55)).",
    "(D14)": "wrong symbol: rows alpha and varphi carry alpha_dot where varphi_dot belongs in the products from "
             "differentiating s_varphi, c_varphi (the same slip as (D15), so it cancels in (45)).",
    "(D15)": "wrong symbol: alpha_dot where varphi_dot belongs (see (D14)).",
    "(D16)": "missing factor: tau_5 = l*c_alpha*u_varphi, printed l*u_varphi (see (44)).",
    "(13)": "sign: with the Euler order of (1) the tangent pitch is theta_w = atan(-c_phi dzeta/dx); phi_w = atan(dzeta/dy) "
            "is exact only where dzeta/dx = 0 (first order otherwise).",
    "(23)": "inconsistent with (35): C_b eta_dot = 1/2 M_dot eta_dot is not the Coriolis/centrifugal term of the "
            "Euler-Lagrange equations, M_dot eta_dot - 1/2 d(eta_dot^T M eta_dot)/d eta.",
    "(62)": "misplaced parentheses: the quotients by u_z,c and u_1,c belong inside atan and arcsin.",
    "(66)": "second case: wrong denominator and sign; the UAV's body-z balance gives "
            "T = (u_1 - m_u g c_phi c_theta - m_u w_dot_u)/(e_z,u . e_r), regular at alpha = pi/2, while the printed "
            "denominator c_alpha(...) vanishes exactly there.",
}


def _m(x) -> sp.Matrix:
    """As a matrix, the hull wet (W = 1): the paper's buoy never leaves the water (32)."""
    return (x if isinstance(x, sp.MatrixBase) else sp.Matrix([x])).xreplace({P["wet"]: 1})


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

    C = Check
    return [
        C("(1)", _pr("(1)"), Ru),
        C("(2)", _pr("(2)"), R2u),
        C("(3)", _pr("(3)"), Rz(S.psi_u)),
        C("(5)", _pr("(5)"), B),
        C("(C4)-(C5)", _m(paper.PRINTED["(C5)"].expr * paper.PRINTED["(C4)"].expr), B, "R_S2C = R_varphi R_alpha"),
        C("(7)", _pr("(7)"), S.r * B[:, 0]),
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
        C("(44)", _pr("(44)"), m.forces["thrust"][:5, :]),
        *[C(f"(45{c})", _pr(f"(45{c})", ph), _m(coupled_res[i]).subs(BUOY_ANGLE_RATES),
            "buoy angle rates zero, placeholders derived") for i, c in enumerate("abcde")],
        C("(50)", _pr("(50)"), slack_rows, "slack model rows r, alpha, varphi/c_alpha"),
        C("(55)", _pr("(55)"), slack_rows.subs({S.r_d: 0, S.r_dd: 0}), "slack rows with r_dot = r_ddot = 0"),
        C("(51) M_dc", _pr("(51) M_dc"), dc["M"]),
        C("(51) b_dc", _pr("(51) b_dc"), dc["b"]),
        C("(51) Phi_dc", _pr("(51) Phi_dc"), dc["Phi"]),
        C("(51) H_dc1", _pr("(51) H_dc1"), dc["H"][0:1, :]),
        C("(56) M_cp", _pr("(56) M_cp"), cp["M"]),
        C("(56) H_cp", _pr("(56) H_cp"), cp["H"].xreplace(cp_sub)),
        C("(56) b_cp", _pr("(56) b_cp"), cp["b"]),
        C("(D14)", _pr("(D14)", ph), ddt_p.subs(BUOY_ANGLE_RATES), "buoy angle rates zero"),
        C("(D15)", _pr("(D15)"), sp.Matrix([m.K.diff(S.alpha), m.K.diff(S.varphi)]).subs(BUOY_ANGLE_RATES),
          "buoy angle rates zero"),
        C("(D16)", _pr("(D16)", ph), m.tau("thrust", "buoyancy")[:5, :]),
        C("(D18)", _pr("(D18)"), m.G),
        C("(22)", _pr("(22)", ph), S.T * B[:, 0] + sp.Matrix([0, 0, P["rho_w"] * P["g"] * m.aux["Upsilon_im"]])),
        C("(23)", sp.Rational(1, 2) * Mb_dot * eta_d, cor_b, "the printed definition applied to the derived M_b"),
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
    ]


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


def max_relative_difference(a: sp.Matrix, b: sp.Matrix, seed: int = 0) -> float:
    """max over N_POINTS random points of |a - b| / max(1, |a|, |b|), 30 digits."""
    if a.shape != b.shape:
        return float("inf")
    syms = sorted((a.free_symbols | b.free_symbols), key=lambda s: s.name)
    fa = sp.lambdify(syms, a, modules="mpmath")
    fb = sp.lambdify(syms, b, modules="mpmath")
    rng = np.random.default_rng(seed)
    worst = 0.0
    with mpmath.workdps(DPS):
        for _ in range(N_POINTS):
            vals = [mpmath.mpf(_domain(s, rng)) for s in syms]
            A, Bv = mpmath.matrix(fa(*vals)), mpmath.matrix(fb(*vals))
            for x, y in zip(A, Bv):
                worst = max(worst, float(abs(x - y) / max(1, abs(x), abs(y))))
    return worst


def agrees(c: Check) -> bool:
    return max_relative_difference(_m(c.printed), _m(c.derived)) < mpmath.mpf(10) ** (-(DPS - 8))


MAX_TEX = 1200


def _tex(e: sp.Expr) -> str:
    """LaTeX with dotted rates; long expressions are summarised by their size."""
    tex = sp.latex(e, symbol_names=dotted_names(e))
    return f"${tex}$" if len(tex) <= MAX_TEX else f"_({sp.count_ops(e)} operations, not shown)_"


def _show(e: sp.Expr) -> sp.Expr:
    """Expanded; trig-simplified when small and free of roots and inverse functions."""
    e = sp.expand(e)
    hard = e.find(lambda a: isinstance(a, (sp.asin, sp.atan)) or (a.is_Pow and not a.exp.is_Integer))
    return sp.trigsimp(e) if sp.count_ops(e) < 150 and not hard else e


def erratum(c: Check) -> str:
    """Markdown for one differing term: the differing entries, printed vs derived."""
    a, b = _m(c.printed), _m(c.derived)
    lines = [f"## {c.key}", "", f"- **Judgement:** {c.judgement}"]
    if c.where:
        lines.append(f"- **Compared:** {c.where}")
    for i in range(a.rows):
        for j in range(a.cols):
            if max_relative_difference(a[i:i + 1, j:j + 1], b[i:i + 1, j:j + 1]) < 1e-20:
                continue
            entry = f"entry ({i + 1},{j + 1})" if a.cols > 1 else f"row {i + 1}"
            lines += [f"- {entry}: printed {_tex(_show(a[i, j]))}",
                      f"  - derived {_tex(_show(b[i, j]))}",
                      f"  - printed − derived {_tex(_show(a[i, j] - b[i, j]))}"]
    return "\n".join(lines) + "\n"


HEADER = """# Errata of the paper's printed equations

Written by `python -m derivation.verify` (`make verify`) from the derivation in
`derivation/`; do not edit by hand. Each entry compares the printed term
(transcribed in `derivation/paper.py`) with the term derived from the system's energies,
and lists the entries that differ. Placeholder entries M_b,ij, D_b,ij, M_u,ij in the
printed coupled equations are replaced by the derived ones, so each equation is judged
on its own.

"""


def run(errata: Path | None = None, out=sys.stdout) -> tuple[list[Check], list[Check]]:
    """Print one line per equation; write the errata file. Returns (agreeing, differing)."""
    good, bad = [], []
    for c in checks():
        ok = agrees(c)
        c.judgement = JUDGEMENTS.get(c.key, "")
        (good if ok else bad).append(c)
        print(f"{c.key:<24} {'agrees' if ok else 'DIFFERS'}  {c.where}", file=out)
    unjudged = [c.key for c in bad if not c.judgement]
    stale = sorted(set(JUDGEMENTS) - {c.key for c in bad})
    if errata is not None:
        errata.parent.mkdir(parents=True, exist_ok=True)
        errata.write_text(HEADER + "\n".join(erratum(c) for c in bad))
    if unjudged or stale:
        raise SystemExit(f"verify: differing without judgement: {unjudged}; judged but agreeing: {stale}")
    print(f"{len(good)} agree, {len(bad)} differ", file=out)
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
