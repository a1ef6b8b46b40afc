"""Checks of derivation/paper.py against facts that hold for the printed text.

These tests check the transcription, not the paper: every relation used here
was confirmed to hold between the printed equations. A few "guard" tests pin
known printed deviations, so that a well-meant "fix" in the transcription
makes them fail.
"""
from __future__ import annotations

import random

import pytest
import sympy as sp

from derivation import paper
from derivation import symbols as S
from derivation.paper import Db, Mb, Mu, get
from derivation.symbols import P

REQUIRED = [
    "(1)", "(2)", "(3)", "(C4)", "(C5)", "(5)", "(7)", "(C6)", "(C7b)", "(C7c)",
    "(C8)", "(C10)", "(C12)", "(25)", "(A1)", "(A2)", "(B3)", "(D13)", "(38)",
    "(40)", "(41)", "(42)", "(43)", "(44)", "(45a)", "(45b)", "(45c)", "(45d)",
    "(45e)", "(50)", "(55)", "(51) M_dc", "(51) b_dc", "(51) Phi_dc", "(51) H_dc1",
    "(56) M_cp", "(56) H_cp", "(56) b_cp", "(D14)", "(D15)", "(D16)", "(D18)",
    "(22)", "(27) M_2u", "(27) C_2u", "(28)", "(46)", "(62)", "(62) intended",
    "(66)", "(11)", "(12)", "(13)", "(15)", "(16)", "(31)", "(34)",
]

SHAPES = {
    "(1)": (3, 3), "(2)": (3, 3), "(3)": (3, 3), "(C4)": (3, 3), "(C5)": (3, 3),
    "(5)": (3, 3), "(7)": (3, 1), "(C6)": (3, 3), "(C7b)": (3, 1), "(C7c)": (3, 1),
    "(C8)": (3, 1), "(C10)": (3, 1), "(C12)": (3, 1), "(25)": (3, 1),
    "(A1)": (6, 6), "(A2)": (6, 6), "(B3)": (6, 6), "(40)": (5, 5), "(41)": (5, 5),
    "(42)": (5, 5), "(43)": (5, 1), "(44)": (5, 1), "(50)": (3, 1), "(55)": (3, 1),
    "(51) M_dc": (3, 3), "(51) b_dc": (3, 3), "(51) Phi_dc": (3, 1),
    "(56) M_cp": (3, 3), "(56) H_cp": (3, 1), "(56) b_cp": (3, 3),
    "(D14)": (5, 1), "(D15)": (2, 1), "(D16)": (5, 1), "(D18)": (11, 1),
    "(22)": (3, 1), "(27) M_2u": (3, 3), "(27) C_2u": (3, 1), "(28)": (3, 1),
    "(62)": (3, 1), "(62) intended": (3, 1), "(66)": (2, 1), "(12)": (3, 1),
    "(13)": (2, 1), "(15)": (2, 1), "(16)": (2, 1),
}
SCALARS = ["(D13)", "(38)", "(45a)", "(45b)", "(45c)", "(45d)", "(45e)",
           "(51) H_dc1", "(46)", "(11)", "(31)", "(34)"]

KNOWN = set(S.q + S.qd + S.qdd + (S.r, S.r_d, S.r_dd, S.t, S.u1, S.u2, S.u3, S.u4, S.T)
            + S.p + S.ENV) | set(paper.EXTRA_SYMBOLS)

q, qd, qdd = S.q, S.qd, S.qdd
ca, sa = sp.cos(S.alpha), sp.sin(S.alpha)
cf, sf = sp.cos(S.varphi), sp.sin(S.varphi)
m_u, l, g = P["m_u"], P["l"], P["g"]


def E(key):
    return get(key).expr


def ddt(expr):
    """Total time derivative through q, r (rates and accelerations as symbols)."""
    out = 0 * expr
    for a, b, c in zip(q + (S.r,), qd + (S.r_d,), qdd + (S.r_dd,)):
        out = out + sp.diff(expr, a) * b + sp.diff(expr, b) * c
    return out


def num_zero(expr, trials=4, seed=1):
    """expr (scalar or Matrix) vanishes at random points of its free symbols."""
    rng = random.Random(seed)
    syms = sorted(expr.free_symbols, key=lambda s: s.name)
    for _ in range(trials):
        vals = {s: rng.uniform(0.2, 1.2) * rng.choice((-1, 1)) if not s.is_positive
                else rng.uniform(0.2, 1.2) for s in syms}
        v = expr.subs(vals).evalf()
        items = list(v) if isinstance(v, sp.MatrixBase) else [v]
        if any(abs(complex(x)) > 1e-9 for x in items):
            return False
    return True


def zero(expr):
    return num_zero(sp.Matrix([expr]) if not isinstance(expr, sp.MatrixBase) else expr)


# ------------------------------------------------------------------ interface
def test_all_required_keys_present():
    missing = [k for k in REQUIRED if k not in paper.PRINTED]
    assert not missing, missing


def test_entries_are_printed_records_with_expected_shapes():
    for key, rec in paper.PRINTED.items():
        assert isinstance(rec, paper.Printed)
        assert key.startswith(rec.label) and rec.label.startswith("(")
        assert isinstance(rec.note, str)
    for key, shape in SHAPES.items():
        assert isinstance(E(key), sp.MatrixBase), key
        assert E(key).shape == shape, key
    for key in SCALARS:
        assert isinstance(E(key), sp.Expr) and not isinstance(E(key), sp.MatrixBase), key


def test_get_unknown_key_raises_clear_keyerror():
    with pytest.raises(KeyError, match=r"\(99z\)"):
        get("(99z)")
    assert get("(45e)") is paper.PRINTED["(45e)"]


def test_free_symbols_are_known():
    for key, rec in paper.PRINTED.items():
        stray = rec.expr.free_symbols - KNOWN
        assert not stray, (key, stray)


def test_symbol_names_unique_and_not_duplicating_symbols_py():
    by_name = {}
    for s in KNOWN:
        assert by_name.setdefault(s.name, s) is s, s.name
    base_names = {s.name for s in KNOWN - set(paper.EXTRA_SYMBOLS)}
    assert not base_names & {s.name for s in paper.EXTRA_SYMBOLS}
    assert paper.alpha is S.alpha and paper.m_u is P["m_u"]
    for key, rec in paper.PRINTED.items():
        for s in rec.expr.free_symbols:
            assert by_name[s.name] is s, (key, s)


def test_placeholders_symmetric():
    for M in (Mb, Db, Mu):
        for i in range(1, 7):
            for j in range(1, 7):
                assert M[(i, j)] is M[(j, i)]
    assert len(set(Mb.values())) == 21


# ------------------------------------------------------------------ rotations
def test_R1_orthogonal_det_one():
    rng = random.Random(3)
    for _ in range(5):
        R = paper.R1(*(rng.uniform(-3, 3) for _ in range(3))).evalf()
        assert (R.T * R - sp.eye(3)).norm() < 1e-12
        assert abs(R.det() - 1) < 1e-12
    assert E("(1)") == paper.R1(S.phi_u, S.theta_u, S.psi_u)


def test_R2_maps_euler_rates_to_body_rate_of_R1():
    R = paper.R1(S.phi_u, S.theta_u, S.psi_u)
    W = R.T * ddt(R)                       # checked numerically (num_zero): no simplify needed
    om = E("(2)") * sp.Matrix([S.phi_u_d, S.theta_u_d, S.psi_u_d])
    assert zero(sp.Matrix([W[2, 1] - om[0], W[0, 2] - om[1], W[1, 0] - om[2]]))


def test_Rz_and_spherical_rotations():
    assert E("(3)") == paper.R1(0, 0, S.psi_u)
    assert sp.expand(E("(5)") - E("(C5)") * E("(C4)")) == sp.zeros(3, 3)
    assert E("(5)") == paper.R_S2C(S.alpha, S.varphi)
    assert sp.simplify(E("(C4)").det()) == -1


def test_positions_and_velocities():
    RS = E("(5)")
    assert sp.expand(E("(7)") - RS * sp.Matrix([S.r, 0, 0])) == sp.zeros(3, 1)
    rb = sp.Matrix([S.x_b, S.y_b, S.z_b])
    assert sp.expand(E("(C10)") - rb - RS * sp.Matrix([l, 0, 0])) == sp.zeros(3, 1)
    assert sp.expand(E("(C12)") - ddt(E("(C10)"))) == sp.zeros(3, 1)
    assert sp.expand(RS * E("(C7b)") - ddt(E("(7)"))) == sp.zeros(3, 1)


def test_thrust_components():
    assert sp.expand(E("(25)") - paper.R1(S.phi_u, S.theta_u, S.psi_u)
                     * sp.Matrix([0, 0, S.u1])) == sp.zeros(3, 1)
    assert sp.expand(E("(C8)") - E("(5)").T * E("(25)")) == sp.zeros(3, 1)


def test_unit_vector_derivatives_C6():
    RS = E("(5)")
    e = [RS[:, i] for i in range(3)]
    C6 = E("(C6)")
    for i in (0, 1):   # rows e_r, e_alpha hold in print
        assert zero(ddt(e[i]) - sum((C6[i, j] * e[j] for j in range(3)), sp.zeros(3, 1)))
    # guard: row e_varphi printed with s_alpha*alpha_dot on e_alpha
    assert C6[2, 0] == -ca * S.varphi_d and C6[2, 1] == sa * S.alpha_d and C6[2, 2] == 0


def test_acceleration_C7c():
    RS = E("(5)")
    acc = ddt(ddt(E("(7)")))
    C7c = E("(C7c)")
    for i in (0, 1):
        assert zero(RS[:, i].dot(acc) - C7c[i])
    # guard: printed e_varphi component has r*varphi_dot*c_alpha, not r*varphi_dd*c_alpha
    assert zero(RS[:, 2].dot(acc) - C7c[2] - S.r * ca * (S.varphi_dd - S.varphi_d))


# ------------------------------------------------------------------ Appendix A/B
def test_A1_A2_B3_symmetric_and_placeholder_maps():
    for key in ("(A1)", "(A2)", "(B3)"):
        assert E(key) == E(key).T
    for (i, j), s in Mb.items():
        assert paper.MB_EXPLICIT[s] == E("(A1)")[i - 1, j - 1]
        assert paper.DB_EXPLICIT[Db[(i, j)]] == E("(A2)")[i - 1, j - 1]
        assert paper.MU_EXPLICIT[Mu[(i, j)]] == E("(B3)")[i - 1, j - 1]
    assert E("(A1)")[:3, 3:] == sp.zeros(3, 3)


def test_A1_translational_block_against_R1():
    R = paper.R1(S.phi_b, S.theta_b, S.psi_b)
    true = P["m_b"] * sp.eye(3) + R * sp.diag(P["a11"], P["a22"], P["a33"]) * R.T
    A1 = E("(A1)")
    for i, j in ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2)):
        assert sp.expand(A1[i, j] - true[i, j]) == 0, (i, j)
    # guard: M_b,23 printed with +a11 (c_phi s_theta)(...)
    assert sp.expand(A1[1, 2] - true[1, 2] - 2 * P["a11"] * R[1, 0] * (-R[2, 0])) == 0


def test_A2_repeats_A1_pattern():
    sub = {P["m_b"]: 0, P["J_b_xx"]: 0, P["J_b_yy"]: 0, P["J_b_zz"]: 0}
    sub.update({P[f"a{k}{k}"]: P[f"b{k}{k}"] for k in range(1, 7)})
    assert sp.expand(E("(A1)").subs(sub, simultaneous=True) - E("(A2)")) == sp.zeros(6, 6)


def test_B3_rotational_block_matches_A1_pattern():
    sub = {P["J_b_xx"]: P["J_u_xx"], P["J_b_yy"]: P["J_u_yy"], P["J_b_zz"]: P["J_u_zz"],
           P["a44"]: 0, P["a55"]: 0, P["a66"]: 0,
           S.phi_b: S.phi_u, S.theta_b: S.theta_u, S.psi_b: S.psi_u}
    assert sp.expand(E("(A1)")[3:, 3:].subs(sub, simultaneous=True)
                     - E("(B3)")[3:, 3:]) == sp.zeros(3, 3)
    assert E("(B3)")[:3, :3] == m_u * sp.eye(3)


# ------------------------------------------------------------------ coupled model
q5d = sp.Matrix(qd[:5])
q5dd = sp.Matrix(qdd[:5])


def test_M15_symmetric_and_buoy_block():
    M = E("(40)")
    assert M == M.T
    assert M[:3, :3] == sp.Matrix(3, 3, lambda i, j: Mb[(i + 1, j + 1)]) + m_u * sp.eye(3)


def test_D13_is_quadratic_form_of_M15():
    rot = lambda M, ids, rates: sum(a * M[(i, j)] * b for i, a in zip(ids, rates)
                                    for j, b in zip(ids, rates))
    K = (q5d.T * E("(40)") * q5d)[0] / 2 \
        + rot(Mb, (4, 5, 6), (S.phi_b_d, S.theta_b_d, S.psi_b_d)) / 2 \
        + rot(Mu, (4, 5, 6), (S.phi_u_d, S.theta_u_d, S.psi_u_d)) / 2
    assert sp.expand(K - E("(D13)")) == 0


def test_D13_matches_its_first_form_with_C12():
    v = sp.Matrix([S.x_b_d, S.y_b_d, S.z_b_d])
    Mb3 = sp.Matrix(3, 3, lambda i, j: Mb[(i + 1, j + 1)])
    K1 = ((v.T * Mb3 * v)[0] + m_u * E("(C12)").dot(E("(C12)"))) / 2
    K2 = E("(D13)").subs({s: 0 for s in (S.phi_b_d, S.theta_b_d, S.psi_b_d,
                                          S.phi_u_d, S.theta_u_d, S.psi_u_d)})
    assert zero(K1 - K2)
    assert sp.simplify(K1 - K2) == 0


def _model_rows():
    xt = sp.Matrix([paper.xt_b_d, paper.yt_b_d, paper.zt_b_d, 0, 0])
    return (E("(40)") * q5dd + E("(41)") * q5d + E("(42)") * xt + E("(43)") - E("(D16)"))


def test_45a_to_45d_follow_from_40_to_43_and_D16():
    rows = _model_rows()
    for i, key in enumerate(("(45a)", "(45b)", "(45c)", "(45d)")):
        assert sp.expand(E(key) - rows[i]) == 0, key


def test_45e_guard_printed_deviation_from_41_43():
    rows = _model_rows()
    dev = m_u * l ** 2 * sa * ca * S.alpha_d * S.varphi_d + m_u * g * l * ca
    assert sp.expand(E("(45e)") - rows[4] - dev) == 0


def test_44_D16_43_D18_38():
    assert sp.expand(E("(44)") - E("(D16)")
                     + sp.Matrix([0, 0, P["rho_w"] * g * paper.Upsilon_im, 0, 0])) \
        == sp.zeros(5, 1)
    assert sp.expand(E("(44)")[3] - l * E("(C8)")[1]) == 0
    assert E("(43)") == E("(D18)")[:5, :]
    assert sp.expand(sp.Matrix([sp.diff(E("(38)"), x) for x in q]) - E("(D18)")) \
        == sp.zeros(11, 1)


def test_D14_rows_1_to_3_are_time_derivatives_of_D13():
    K = E("(D13)")
    for i in range(3):
        assert sp.expand(ddt(sp.diff(K, qd[i])) - E("(D14)")[i]) == 0, i


def test_D14_minus_D15_is_M15_qdd_plus_C15_qd():
    dK = E("(D14)") - sp.Matrix([0, 0, 0, E("(D15)")[0], E("(D15)")[1]])
    assert sp.expand(dK - E("(40)") * q5dd - E("(41)") * q5d) == sp.zeros(5, 1)
    for e in dK:   # the printed velocity products cancel between (D14) and (D15)
        assert not sp.expand(e).has(S.x_b_d, S.y_b_d, S.z_b_d)


def test_45d_from_D14_D15_D18_D16():
    lhs = E("(D14)")[3] - E("(D15)")[0] + E("(D18)")[3] - E("(D16)")[3]
    assert sp.expand(lhs - E("(45d)")) == 0


def test_22_is_RS2C_T_plus_buoyancy():
    F = E("(5)") * sp.Matrix([S.T, 0, 0]) + sp.Matrix(
        [0, 0, P["rho_w"] * g * paper.Upsilon_im])
    assert sp.expand(E("(22)") - F) == sp.zeros(3, 1)


# ------------------------------------------------------------------ Section 3
def test_51_first_row_reproduces_50():
    rhs = E("(51) Phi_dc")[0] * S.T + E("(51) H_dc1") + E("(51) b_dc")[0, 0] * E("(C8)")[0]
    assert sp.expand(E("(50)")[0] - (E("(51) M_dc")[0, 0] * S.r_dd - rhs)) == 0
    assert E("(51) b_dc") == sp.diag(1, S.r, S.r)


def test_55_vs_50():
    z = E("(50)").subs({S.r_d: 0, S.r_dd: 0})
    d = E("(55)") - z
    assert sp.expand(d[0]) == 0
    # guard: (50) prints u_alpha, u_varphi without the factor r that (55) has
    assert sp.expand(d[1] + (S.r - 1) * E("(C8)")[1]) == 0
    assert sp.expand(d[2] + (S.r - 1) * E("(C8)")[2]) == 0


def test_56_is_55_in_body_surge_sway():
    cp, sp_ = sp.cos(S.psi_b), sp.sin(S.psi_b)
    sub = {S.x_b_dd: cp * paper.du_b - sp_ * paper.dv_b,
           S.y_b_dd: sp_ * paper.du_b + cp * paper.dv_b}
    X = sp.Matrix([paper.du_b, S.alpha_dd, S.varphi_dd])
    rhs = (sp.Matrix([-1, 0, 0]) * S.T + E("(56) H_cp") + E("(56) b_cp") * E("(C8)"))
    assert sp.expand(E("(55)").subs(sub) - (E("(56) M_cp") * X - rhs)) == sp.zeros(3, 1)


def test_27_and_28():
    J = sp.diag(P["J_u_xx"], P["J_u_yy"], P["J_u_zz"])
    assert E("(27) M_2u") == J * E("(2)")
    rates = {S.phi_u_d: 0, S.theta_u_d: 0, S.psi_u_d: 0}
    assert E("(27) C_2u").subs(rates) == sp.zeros(3, 1)
    lam = sp.Symbol("lam", positive=True)
    scaled = E("(27) C_2u").subs({s: lam * s for s in rates}, simultaneous=True)
    assert sp.expand(scaled - lam ** 2 * E("(27) C_2u")) == sp.zeros(3, 1)
    tau = E("(28)")
    rgh = sp.Matrix([P["x_GH_u"], P["y_GH_u"], P["z_GH_u"]])
    assert tau.subs({P["x_GH_u"]: 0, P["y_GH_u"]: 0, P["z_GH_u"]: 0}) == \
        sp.Matrix([S.u2, S.u3, S.u4])
    assert sp.expand((tau - sp.Matrix([S.u2, S.u3, S.u4])).dot(rgh)) == 0
    # the moment arm force is R1^T R_S2C [-T,0,0]: check one point numerically
    f = paper.R1(S.phi_u, S.theta_u, S.psi_u).T * E("(5)") * sp.Matrix([-S.T, 0, 0])
    assert zero(tau - sp.Matrix([S.u2, S.u3, S.u4]) - rgh.cross(f))


def test_62_printed_and_intended():
    psi = paper.psi_c
    phi_c, th_c, u1c = 0.3, -0.4, 2.0
    R = paper.R1(phi_c, th_c, psi)
    ux, uy, uz = (R * sp.Matrix([0, 0, u1c]))
    vals = {paper.u_xc: ux, paper.u_yc: uy, paper.u_zc: uz}
    for p in (0.7, -1.9):
        v = [sp.N(e.subs(vals).subs(psi, p)) for e in E("(62) intended")]
        assert abs(v[0] - u1c) < 1e-12 and abs(v[1] - phi_c) < 1e-12 \
            and abs(v[2] - th_c) < 1e-12
    pr, it = E("(62)"), E("(62) intended")
    assert pr[0] == it[0]
    assert sp.simplify(pr[1] * paper.u_zc - sp.atan(it[1].args[0] * paper.u_zc)) == 0
    assert pr[1] != it[1] and pr[2] != it[2]


def test_66_46_31_34():
    T1, T2 = E("(66)")
    assert T1.has(paper.du_b, paper.u_b, paper.Dp_b_11, S.psi_b)
    assert T2.has(paper.dw_u, S.u1, S.psi_u)
    assert sp.sin(E("(46)")) == (paper.zbar_u - S.z_b) / paper.rbar
    assert sp.simplify(E("(31)") * sa - P["m_b"] * g) == 0
    assert E("(34)").subs(paper.V, 0) == S.omega_w[0]


# ------------------------------------------------------------------ water model
def test_water_model_relations():
    A, w, psw, sig = S.A_w[0], S.omega_w[0], S.psi_w[0], S.sigma_w[0]
    k = w ** 2 / g
    zeta = E("(11)")
    assert zeta == A * sp.sin(-k * paper.xw * sp.cos(psw) - k * paper.yw * sp.sin(psw)
                              + w * S.t + sig)
    U = E("(12)")
    assert sp.simplify(U[2].subs(paper.zw, 0) - sp.diff(zeta, S.t)) == 0
    assert sp.simplify(U[0] * sp.sin(psw) - U[1] * sp.cos(psw)) == 0
    # as printed: tan(phi_w) = d zeta/dy, tan(theta_w) = d zeta/dx
    ang = E("(13)")
    assert sp.simplify(sp.tan(ang[0]) - sp.diff(zeta, paper.yw)) == 0
    assert sp.simplify(sp.tan(ang[1]) - sp.diff(zeta, paper.xw)) == 0
    us = E("(15)")
    assert sp.simplify(us.dot(us) - (A ** 2 * w * k * sp.exp(2 * k * paper.zw)) ** 2) == 0
    assert sp.simplify(E("(16)").dot(E("(16)")) - S.U_1 ** 2) == 0
