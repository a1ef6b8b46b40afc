"""Independent, SymPy-free confirmation of the printed errata that change the dynamics.

The reference ("truth") here is a plain-numpy model of the tethered UAV-buoy system
built only from its energies and forces (paper Sections 2.3-2.8, no printed equation
of motion is reused):

* kinetic energy K(q, q_dot): UAV point mass at r_u = r_b + r e_r (r = l when taut,
  r the 12th coordinate when slack), UAV rotation 1/2 Omega^T J_u Omega with
  Omega = R_2 Xi_dot, buoy translation 1/2 r_b_dot^T R_1 M'_1 R_1^T r_b_dot and buoy
  rotation 1/2 omega_b^T M'_2 omega_b;
* potential U = m_b g z_b + m_u g z_u;
* the Euler-Lagrange left side d/dt(dL/dq_dot) - dL/dq by central finite differences
  (dL/dq_dot and its q_dot-Hessian are exact up to rounding because L is quadratic in
  q_dot; the q-derivatives use Richardson-extrapolated central differences);
* generalized forces by virtual work, Q = J^T F with J = dr/dq from central
  differences (thrust F = R_1,u [0, 0, u1], tension, buoyancy, damping).

The UAV velocity inside K is the complex-step directional derivative of r_u(q), which is
exact to rounding and keeps the nested finite differences clean.

SymPy is used only to *evaluate* the transcribed printed equations
(``derivation.paper.PRINTED``) through ``lambdify``; every placeholder (M_b_ij, D_b_ij,
relative velocities, ...) is fed the numpy value. Each erratum test asserts that the
printed equation misses the truth by far more than the finite-difference error and
that the correctly formed numpy version is consistent; positive controls assert that
the printed equations that are right do agree.
"""
from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

from derivation.paper import PRINTED

ROOT = Path(__file__).resolve().parents[1]

PI = np.pi
N_STATES = 24
SEED = 20240607

# coordinate indices: q = [x_b, y_b, z_b, alpha, varphi, phi_u, theta_u, psi_u,
#                          phi_b, theta_b, psi_b, (r)]
XB, YB, ZB, AL, VP, PHU, THU, PSU, PHB, THB, PSB, RR = range(12)
Q_NAMES = ("x_b", "y_b", "z_b", "alpha", "varphi", "phi_u", "theta_u", "psi_u",
           "phi_b", "theta_b", "psi_b", "r")

FD_REL = 1e-7      # accuracy asserted for the finite-difference truth (calibration test)
AGREE_REL = 1e-6   # tolerance for "printed equation agrees with the truth"
DISAGREE_REL = 1e-3  # "printed equation disagrees": relative miss larger than this ...
MOST = 0.8           # ... at this fraction of the random states (at least)


# =====================================================================================
# Rotations, spherical frame (numpy; work for complex arguments too)
# =====================================================================================
def Rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0 * a, 0 * a], [0 * a, c, -s], [0 * a, s, c]])


def Ry(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0 * a, s], [0 * a, 1 + 0 * a, 0 * a], [-s, 0 * a, c]])


def Rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0 * a], [s, c, 0 * a], [0 * a, 0 * a, 1 + 0 * a]])


def R1(phi, theta, psi):
    """(1) as stated in the text: R_1 = R_z(psi) R_x(phi) R_y(theta), body -> W."""
    return Rz(psi) @ Rx(phi) @ Ry(theta)


def R2(phi, theta):
    """(2): Omega = R_2 Xi_dot (checked against vee(R_1^T R_1_dot) in a test)."""
    cf, sf, ct, st = np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta)
    return np.array([[ct, 0 * ct, -cf * st], [0 * ct, 1 + 0 * ct, sf], [st, 0 * ct, cf * ct]])


def e_r(alpha, varphi):
    ca = np.cos(alpha)
    return np.array([ca * np.cos(varphi), ca * np.sin(varphi), np.sin(alpha)])


def vee(S):
    return np.array([S[2, 1], S[0, 2], S[1, 0]])


# =====================================================================================
# Finite differences
# =====================================================================================
def central(f, h):
    """Richardson-extrapolated central difference of f(s) at s = 0 (O(h^4))."""
    d1 = (f(h) - f(-h)) / (2 * h)
    d2 = (f(h / 2) - f(-h / 2)) / h
    return (4 * d2 - d1) / 3


def second(f, h):
    """Richardson-extrapolated central second difference of f(s) at s = 0."""
    f0 = f(0.0)
    d1 = (f(h) - 2 * f0 + f(-h)) / h ** 2
    d2 = (f(h / 2) - 2 * f0 + f(-h / 2)) / (h / 2) ** 2
    return (4 * d2 - d1) / 3


def jac(fun, q, h=1e-3):
    """dfun/dq by Richardson central differences, shape (m, n)."""
    cols = []
    for k in range(len(q)):
        e = np.zeros(len(q))
        e[k] = 1.0
        cols.append(central(lambda s: fun(q + s * e), h))
    return np.array(cols).T


HV = 1e-2   # step in q_dot: L is quadratic in q_dot, so central differences are exact
HQ = 2e-3   # step in q (Richardson)


def grad_qd(L, q, qd):
    n = len(q)
    g = np.empty(n)
    for i in range(n):
        e = np.zeros(n)
        e[i] = HV
        g[i] = (L(q, qd + e) - L(q, qd - e)) / (2 * HV)
    return g


def hess_qd(L, q, qd):
    n = len(q)
    H = np.empty((n, n))
    for j in range(n):
        e = np.zeros(n)
        e[j] = HV
        H[:, j] = (grad_qd(L, q, qd + e) - grad_qd(L, q, qd - e)) / (2 * HV)
    return 0.5 * (H + H.T)


def grad_q(L, q, qd, h=HQ):
    n = len(q)
    g = np.empty(n)
    for i in range(n):
        e = np.zeros(n)
        e[i] = 1.0
        g[i] = central(lambda s: L(q + s * e, qd), h)
    return g


def ddt_grad_qd(L, q, qd, qdd, h=HQ, H=None):
    """d/dt dL/dq_dot = sum_j d2L/dq_dot dq_j q_dot_j + sum_j d2L/dq_dot dq_dot_j q_ddot_j."""
    if H is None:
        H = hess_qd(L, q, qd)
    mixed = central(lambda s: grad_qd(L, q + s * qd, qd), h)
    return H @ qdd + mixed


def euler_lagrange(L, q, qd, qdd, h=HQ):
    """(d/dt dL/dq_dot - dL/dq, mass matrix d2L/dq_dot2)."""
    H = hess_qd(L, q, qd)
    return ddt_grad_qd(L, q, qd, qdd, h, H) - grad_q(L, q, qd, h), H


# =====================================================================================
# The independent model
# =====================================================================================
def rho_of(q, prm):
    return q[RR] if len(q) > RR else prm["l"]


def r_u_of(q, prm):
    """(9): r_u = r_b + r e_r."""
    return q[0:3] + rho_of(q, prm) * e_r(q[AL], q[VP])


def r_b_of(q, prm):
    return q[0:3] + 0 * q[AL]


def v_u_of(q, qd, prm, h=1e-30):
    """r_u_dot by the complex-step directional derivative (exact to rounding)."""
    return np.imag(r_u_of(q + 1j * h * qd, prm)) / h


def M1p(prm):
    return np.array([prm["m_b"] + prm["a11"], prm["m_b"] + prm["a22"], prm["m_b"] + prm["a33"]])


def M2p(prm):
    return np.array([prm["J_b_xx"] + prm["a44"], prm["J_b_yy"] + prm["a55"],
                     prm["J_b_zz"] + prm["a66"]])


def Ju(prm):
    return np.array([prm["J_u_xx"], prm["J_u_yy"], prm["J_u_zz"]])


def K_uav_trans(q, qd, prm):
    v = v_u_of(q, qd, prm)
    return 0.5 * prm["m_u"] * v @ v


def K_uav_rot(q, qd, prm):
    Om = R2(q[PHU], q[THU]) @ qd[PHU:PSU + 1]
    return 0.5 * Om @ (Ju(prm) * Om)


def K_buoy_trans(q, qd, prm):
    nu = R1(q[PHB], q[THB], q[PSB]).T @ qd[0:3]
    return 0.5 * nu @ (M1p(prm) * nu)


def K_buoy_rot(q, qd, prm):
    om = R2(q[PHB], q[THB]) @ qd[PHB:PSB + 1]
    return 0.5 * om @ (M2p(prm) * om)


def K_total(q, qd, prm):
    return (K_uav_trans(q, qd, prm) + K_uav_rot(q, qd, prm)
            + K_buoy_trans(q, qd, prm) + K_buoy_rot(q, qd, prm))


def U_total(q, prm):
    return prm["g"] * (prm["m_b"] * q[ZB] + prm["m_u"] * r_u_of(q, prm)[2])


def thrust_W(q, u1):
    return R1(q[PHU], q[THU], q[PSU]) @ np.array([0.0, 0.0, u1])


def D_b_numpy(q, prm):
    """Buoy damping in W, R_1 diag(b_11, b_22, b_33) R_1^T (23)."""
    R = R1(q[PHB], q[THB], q[PSB])
    return R @ np.diag([prm["b11"], prm["b22"], prm["b33"]]) @ R.T


def M_b_numpy(q, prm):
    R = R1(q[PHB], q[THB], q[PSB])
    return R @ np.diag(M1p(prm)) @ R.T


# =====================================================================================
# Random states and their finite-difference truth
# =====================================================================================
TABLE1 = dict(
    m_u=5.0, J_u_xx=0.16, J_u_yy=0.16, J_u_zz=0.22,
    m_b=12.5, J_b_xx=0.07, J_b_yy=0.21, J_b_zz=0.21,
    a11=0.625, a22=19.6, a33=12.5, a44=0.065, a55=0.068, a66=0.105,
    # Table 1 has b_11 = b_22 = 0 and b_2 = 0; positive values exercise every entry
    b11=2.0, b22=8.0, b33=27.5, b44=0.05, b55=0.06, b66=0.07,
    l=7.0, g=9.81, rho_w=1000.0,
)


def random_params(rng):
    return {k: (v if k in ("g", "rho_w") else v * rng.uniform(0.7, 1.3))
            for k, v in TABLE1.items()}


def random_state(rng):
    prm = random_params(rng)
    q = np.empty(12)
    q[0:3] = rng.uniform(-5, 5, 3)
    q[AL] = rng.uniform(-1.2, 1.2)
    q[VP] = rng.uniform(-PI, PI)
    q[PHU:PSU] = rng.uniform(-0.6, 0.6, 2)
    q[PSU] = rng.uniform(-PI, PI)
    q[PHB:PSB] = rng.uniform(-0.5, 0.5, 2)
    q[PSB] = rng.uniform(-PI, PI)
    q[RR] = rng.uniform(0.4, 1.0) * prm["l"]
    qd = rng.uniform(-1, 1, 12)
    qd[PHB:PSB + 1] = 0.0   # buoy angle rates: neglected in M_dot by the paper (Sec. 2.8)
    qdd = rng.uniform(-2, 2, 12)
    ex = dict(u1=rng.uniform(20, 120), T=rng.uniform(1, 60),
              Upsilon_im=rng.uniform(0.01, 0.05), xt=rng.uniform(-1, 1, 3))
    return prm, q, qd, qdd, ex


class Truth:
    """Finite-difference truth at one random state."""

    def __init__(self, prm, q12, qd12, qdd12, ex):
        self.prm, self.ex = prm, ex
        self.q12, self.qd12, self.qdd12 = q12, qd12, qdd12
        self.q, self.qd, self.qdd = q12[:11], qd12[:11], qdd12[:11]
        L = lambda q, qd: K_total(q, qd, prm) - U_total(q, prm)  # noqa: E731
        K = lambda q, qd: K_total(q, qd, prm)  # noqa: E731
        self.L, self.K = L, K
        # taut (11 coordinates, r = l) and slack (12 coordinates, r free)
        self.EL, self.M = euler_lagrange(L, self.q, self.qd, self.qdd)
        self.EL_s, self.M_s = euler_lagrange(L, q12, qd12, qdd12)
        # K alone, for (D14)/(D15)
        self.ddt_dK = ddt_grad_qd(K, self.q, self.qd, self.qdd)
        self.dKdq = grad_q(K, self.q, self.qd)
        # generalized forces by virtual work
        u1, T = ex["u1"], ex["T"]
        F = thrust_W(self.q, u1)
        J_u = jac(lambda q: r_u_of(q, prm), self.q)
        J_b = jac(lambda q: r_b_of(q, prm), self.q)
        J_us = jac(lambda q: r_u_of(q, prm), q12)
        J_bs = jac(lambda q: r_b_of(q, prm), q12)
        er = e_r(q12[AL], q12[VP])
        self.F = F
        self.Q_thrust = J_u.T @ F
        self.Q_buoyancy = J_b.T @ np.array([0, 0, prm["rho_w"] * prm["g"] * ex["Upsilon_im"]])
        self.D_b = D_b_numpy(self.q, prm)
        self.Q_damp = J_b.T @ (-self.D_b @ ex["xt"])
        self.Q_s = J_us.T @ (F - T * er) + J_bs.T @ (T * er)   # thrust + tension, slack
        # buoy inertia in W from the FD Hessian of the buoy's translational energy
        self.M_b = hess_qd(lambda q, qd: K_buoy_trans(q, qd, prm), self.q, self.qd)[0:3, 0:3]
        self.M_b_rot = hess_qd(lambda q, qd: K_buoy_rot(q, qd, prm), self.q, self.qd)[8:11, 8:11]
        self.M_u_rot = hess_qd(lambda q, qd: K_uav_rot(q, qd, prm), self.q, self.qd)[5:8, 5:8]
        # thrust components on the spherical unit vectors, from numpy
        dr_da = jac(lambda a: e_r(a[0], q12[VP]), np.array([q12[AL]]))[:, 0]
        dr_dp = jac(lambda p: e_r(q12[AL], p[0]), np.array([q12[VP]]))[:, 0]
        self.u_r, self.u_al, self.u_vp = F @ er, F @ dr_da, F @ dr_dp / np.cos(q12[AL])

    def values(self, slack=False):
        """Numerical value of every symbol the printed equations use."""
        prm, ex = self.prm, self.ex
        q, qd, qdd = (self.q12, self.qd12, self.qdd12) if slack else (
            np.append(self.q, prm["l"]), np.append(self.qd, 0.0), np.append(self.qdd, 0.0))
        v = dict(prm)
        for i, n in enumerate(Q_NAMES):
            v[n], v[n + "_d"], v[n + "_dd"] = q[i], qd[i], qdd[i]
        v.update(u1=ex["u1"], T=ex["T"], Upsilon_im=ex["Upsilon_im"])
        v.update(xt_b_d=ex["xt"][0], yt_b_d=ex["xt"][1], zt_b_d=ex["xt"][2])
        for i in range(3):
            for j in range(3):
                v[f"M_b_{i + 1}{j + 1}"] = self.M_b[i, j]
                v[f"D_b_{i + 1}{j + 1}"] = self.D_b[i, j]
                v[f"M_b_{i + 4}{j + 4}"] = self.M_b_rot[i, j]
                v[f"M_u_{i + 4}{j + 4}"] = self.M_u_rot[i, j]
        return v


@lru_cache(maxsize=None)
def truths() -> tuple[Truth, ...]:
    rng = np.random.default_rng(SEED)
    return tuple(Truth(*random_state(rng)) for _ in range(N_STATES))


# =====================================================================================
# Evaluating the printed equations
# =====================================================================================
@lru_cache(maxsize=None)
def _compiled(key):
    expr = PRINTED[key].expr
    syms = sorted(expr.free_symbols, key=lambda s: s.name)
    return tuple(s.name for s in syms), sp.lambdify(syms, expr, modules="numpy")


def printed(key, values):
    names, f = _compiled(key)
    out = f(*[values[n] for n in names])
    return np.array(out, dtype=float).squeeze() if isinstance(out, (list, np.ndarray)) \
        else float(out)


def frac_disagree(miss, scale):
    rel = np.abs(np.asarray(miss)) / np.asarray(scale)
    return float(np.mean(rel > DISAGREE_REL)), rel


def assert_agree(a, b, scale, tol=AGREE_REL):
    rel = np.max(np.abs(np.asarray(a) - np.asarray(b)) / np.asarray(scale))
    assert rel < tol, rel


def assert_disagree(a, b, scale):
    frac, rel = frac_disagree(np.asarray(a) - np.asarray(b), scale)
    assert frac >= MOST, (frac, np.sort(rel))
    # and never by an amount comparable to the finite-difference error
    assert np.median(rel) > 1e3 * FD_REL, np.median(rel)


def ca_(t):
    return np.cos(t.q[AL])


def torque_scale(t, r=None):
    r = t.prm["l"] if r is None else r
    return r * (t.prm["m_u"] * t.prm["g"] + t.ex["u1"])


# =====================================================================================
# 0. Calibration: the finite-difference truth itself
# =====================================================================================
def test_fd_truth_is_step_size_independent():
    for t in truths()[:4]:
        for L, q, qd, qdd, EL in ((t.L, t.q, t.qd, t.qdd, t.EL),
                                  (t.L, t.q12, t.qd12, t.qdd12, t.EL_s)):
            EL2, _ = euler_lagrange(L, q, qd, qdd, h=2 * HQ)
            assert_agree(EL2, EL, torque_scale(t), tol=FD_REL)


def test_fd_truth_matches_newton_for_the_uav_point_mass():
    """EL of 1/2 m_u |r_u_dot|^2 - m_u g z_u equals J_u^T m_u (r_u_ddot + g e_z), with
    r_u_ddot the second difference of r_u(q + t q_dot + t^2/2 q_ddot) (taut and slack)."""
    for t in truths()[:6]:
        prm = t.prm
        for q, qd, qdd in ((t.q, t.qd, t.qdd), (t.q12, t.qd12, t.qdd12)):
            L = lambda q, qd: K_uav_trans(q, qd, prm) - prm["m_u"] * prm["g"] * r_u_of(q, prm)[2]  # noqa: E731,E501
            EL, _ = euler_lagrange(L, q, qd, qdd)
            a_u = second(lambda s: r_u_of(q + s * qd + 0.5 * s * s * qdd, prm), 1e-2)
            J_u = jac(lambda q: r_u_of(q, prm), q)
            newton = J_u.T @ (prm["m_u"] * (a_u + np.array([0, 0, prm["g"]])))
            assert_agree(EL, newton, torque_scale(t), tol=FD_REL)


def test_fd_truth_buoy_translation_is_M_b_r_ddot():
    """With the buoy angle rates zero, EL of the buoy's translational energy is
    R_1 M'_1 R_1^T r_b_ddot; the FD Hessian equals R_1 M'_1 R_1^T."""
    for t in truths()[:6]:
        L = lambda q, qd: K_buoy_trans(q, qd, t.prm)  # noqa: E731
        EL, _ = euler_lagrange(L, t.q, t.qd, t.qdd)
        Mb = M_b_numpy(t.q, t.prm)
        assert_agree(EL[0:3], Mb @ t.qdd[0:3], 100.0, tol=FD_REL)
        assert_agree(t.M_b, Mb, 30.0, tol=FD_REL)


def test_2_R2_is_the_body_rate_map_of_R1():
    """Using (2) in the truth is legitimate: R_2 Xi_dot = vee(R_1^T dR_1/dt) for (1)."""
    rng = np.random.default_rng(SEED + 1)
    for _ in range(N_STATES):
        Xi, Xid = rng.uniform(-0.7, 0.7, 3), rng.uniform(-1, 1, 3)
        R = R1(*Xi)
        Rd = central(lambda s: R1(*(Xi + s * Xid)), 1e-3)
        assert np.allclose(vee(R.T @ Rd), R2(Xi[0], Xi[1]) @ Xid, atol=1e-10)
        assert np.allclose(R.T @ Rd, -(R.T @ Rd).T, atol=1e-10)


# =====================================================================================
# Positive controls: printed equations that are right agree with the FD truth
# =====================================================================================
def test_C12_uav_velocity_agrees_with_finite_difference():
    for t in truths():
        v_fd = central(lambda s: r_u_of(t.q + s * t.qd, t.prm), 1e-3)
        assert_agree(printed("(C12)", t.values()), v_fd, 10.0)


@pytest.mark.parametrize("key,row", [("(45a)", XB), ("(45b)", YB), ("(45c)", ZB),
                                     ("(45d)", AL)])
def test_45abcd_agree_with_finite_difference_lagrangian(key, row):
    """Residuals of (45a)-(45d) equal EL_i - Q_i (thrust, buoyancy, damping D_b x~)."""
    for t in truths():
        truth = t.EL[row] - (t.Q_thrust + t.Q_buoyancy + t.Q_damp)[row]
        assert_agree(printed(key, t.values()), truth, torque_scale(t))


def test_40_inertia_matrix_agrees_with_fd_hessian():
    for t in truths():
        assert_agree(printed("(40)", t.values()), t.M[0:5, 0:5], t.prm["m_u"] * t.prm["l"] ** 2)


def test_40_41_43_assembled_rows_agree_with_fd_lagrangian():
    """M_1-5 q_ddot + C_1-5 q_dot + G_1-5 of (40)-(43) is the FD Euler-Lagrange left side
    (the printed C and G rows 4-5 are right; (45e) is not assembled from them)."""
    for t in truths():
        v = t.values()
        lhs = (printed("(40)", v) @ t.qdd[0:5] + printed("(41)", v) @ t.qd[0:5]
               + printed("(43)", v))
        assert_agree(lhs, t.EL[0:5], torque_scale(t))


def test_D18_potential_gradient_agrees():
    for t in truths():
        dU = grad_q(lambda q, qd: U_total(q, t.prm), t.q, t.qd)
        assert_agree(printed("(D18)", t.values()), dU, torque_scale(t))


def test_D13_kinetic_energy_agrees():
    for t in truths():
        assert_agree(printed("(D13)", t.values()), t.K(t.q, t.qd), 100.0)


def test_D14_rows_1_to_3_agree():
    for t in truths():
        assert_agree(printed("(D14)", t.values())[0:3], t.ddt_dK[0:3], torque_scale(t))


def test_D14_minus_D15_gives_the_right_alpha_and_varphi_rows():
    """The wrong alpha_dot/varphi_dot factors of (D14) rows 4-5 and (D15) cancel in
    d/dt dK/dq_dot - dK/dq, which is why (45d) comes out right."""
    for t in truths():
        v = t.values()
        combo = printed("(D14)", v)[3:5] - printed("(D15)", v)
        assert_agree(combo, t.ddt_dK[3:5] - t.dKdq[3:5], torque_scale(t))


def test_50_radial_row_agrees_with_slack_lagrangian():
    for t in truths():
        truth = t.EL_s[RR] - t.Q_s[RR]
        assert_agree(printed("(50)", t.values(slack=True))[0], truth, torque_scale(t))


def test_55_agrees_with_taut_lagrangian():
    """(55) (r = l) keeps r u_alpha, r u_varphi: rows 2-3 equal the taut EL rows
    alpha and varphi / c_alpha; row 1 equals the slack r-row at r = l, r_dot = r_ddot = 0."""
    for t in truths():
        p = printed("(55)", t.values())
        assert_agree(p[1], t.EL[AL] - t.Q_thrust[AL], torque_scale(t))
        assert_agree(p[2], (t.EL[VP] - t.Q_thrust[VP]) / ca_(t), torque_scale(t))
        q, qd, qdd = t.q12.copy(), t.qd12.copy(), t.qdd12.copy()
        q[RR], qd[RR], qdd[RR] = t.prm["l"], 0.0, 0.0
        EL, _ = euler_lagrange(t.L, q, qd, qdd, h=HQ)
        er = e_r(q[AL], q[VP])
        Q_r = jac(lambda q: r_u_of(q, t.prm), q)[:, RR] @ (t.F - t.ex["T"] * er) \
            + jac(lambda q: r_b_of(q, t.prm), q)[:, RR] @ (t.ex["T"] * er)
        assert_agree(p[0], EL[RR] - Q_r, torque_scale(t))


def test_44_D16_first_four_generalized_forces_agree():
    for t in truths():
        v = t.values()
        assert_agree(printed("(44)", v)[0:4], t.Q_thrust[0:4], torque_scale(t))
        assert_agree(printed("(D16)", v)[0:4], (t.Q_thrust + t.Q_buoyancy)[0:4],
                     torque_scale(t))


def test_27_newton_euler_of_the_uav_agrees():
    """M_2u Xi_ddot + C_2u Xi_dot of (27) is J Omega_dot + Omega x J Omega (body frame)."""
    for t in truths():
        v = t.values()
        Xi, Xid, Xidd = t.q[PHU:PSU + 1], t.qd[PHU:PSU + 1], t.qdd[PHU:PSU + 1]
        _, body = newton_euler(Xi, Xid, Xidd, Ju(t.prm))
        lhs = printed("(27) M_2u", v) @ Xidd + printed("(27) C_2u", v)
        assert_agree(lhs, body, 1.0)


# =====================================================================================
# Errata
# =====================================================================================
def test_45e_disagrees_with_finite_difference_lagrangian():
    """(45e) vs EL_varphi - Q_varphi. The miss is exactly the sum of three slips:
    Coriolis factor 1 instead of 2, a spurious m_u g l c_alpha (dU/dvarphi = 0) and
    l u_varphi instead of l c_alpha u_varphi."""
    P_, T_, S_ = [], [], []
    for t in truths():
        m, l, g = t.prm["m_u"], t.prm["l"], t.prm["g"]
        a, ad, vd = t.q[AL], t.qd[AL], t.qd[VP]
        truth = t.EL[VP] - t.Q_thrust[VP]
        pr = printed("(45e)", t.values())
        P_.append(pr), T_.append(truth), S_.append(torque_scale(t))
        slips = (m * l ** 2 * np.sin(a) * np.cos(a) * ad * vd + m * g * l * np.cos(a)
                 - l * (1 - np.cos(a)) * t.u_vp)
        assert_agree(pr - truth, slips, torque_scale(t))
        # the correctly formed row, in numpy, is the truth
        fixed = (m * l * np.cos(a) * (-np.sin(t.q[VP]) * t.qdd[XB] + np.cos(t.q[VP]) * t.qdd[YB])
                 + m * l ** 2 * np.cos(a) ** 2 * t.qdd[VP]
                 - 2 * m * l ** 2 * np.sin(a) * np.cos(a) * ad * vd - l * np.cos(a) * t.u_vp)
        assert_agree(fixed, truth, torque_scale(t))
    assert_disagree(P_, T_, S_)


def test_44_D16_tau5_disagrees_with_virtual_work():
    """tau_5 = dr_u/dvarphi . F = l c_alpha u_varphi; (44) and (D16) print l u_varphi."""
    for key in ("(44)", "(D16)"):
        P_, T_, S_ = [], [], []
        for t in truths():
            pr = printed(key, t.values())[VP]
            assert_agree(t.Q_thrust[VP], ca_(t) * pr, torque_scale(t))
            assert_agree(t.Q_thrust[VP], t.prm["l"] * ca_(t) * t.u_vp, torque_scale(t))
            # relative to the size of the force itself: the miss is (1 - c_alpha) l |u_varphi|
            P_.append(pr), T_.append(t.Q_thrust[VP]), S_.append(t.prm["l"] * abs(t.u_vp))
        assert_disagree(P_, T_, S_)


def test_50_alpha_varphi_rows_disagree_with_slack_lagrangian():
    """(50) rows 2-3 print u_alpha, u_varphi where the slack Lagrangian gives r u_alpha
    and (after dividing the varphi row by c_alpha) r u_varphi. All acceleration
    coefficients match, so the miss is exactly (r - 1) u_alpha and (r - 1) u_varphi."""
    names = ["x_b_dd", "y_b_dd", "z_b_dd", "alpha_dd", "varphi_dd", "r_dd"]
    cols = [XB, YB, ZB, AL, VP, RR]
    P2, T2, P3, T3, S_ = [], [], [], [], []
    for t in truths():
        v = t.values(slack=True)
        r, c = t.q12[RR], np.cos(t.q12[AL])
        p = printed("(50)", v)
        tr2 = t.EL_s[AL] - t.Q_s[AL]
        tr3 = (t.EL_s[VP] - t.Q_s[VP]) / c
        assert_agree(p[1] - tr2, (r - 1) * t.u_al, torque_scale(t, r))
        assert_agree(p[2] - tr3, (r - 1) * t.u_vp, torque_scale(t, r))
        # acceleration coefficients of the printed rows (numerically, from linearity)
        v0 = dict(v, **{n: 0.0 for n in names})
        p0 = printed("(50)", v0)
        for n, k in zip(names, cols):
            pk = printed("(50)", dict(v0, **{n: 1.0})) - p0
            scale = t.prm["m_u"] * max(r, 1.0) ** 2
            assert_agree(pk[1], t.M_s[AL, k], scale)
            assert_agree(pk[2], t.M_s[VP, k] / c, scale)
            assert_agree(pk[0], t.M_s[RR, k], scale)
        P2.append(p[1]), T2.append(tr2), P3.append(p[2]), T3.append(tr3)
        S_.append(torque_scale(t, r))
    assert_disagree(P2, T2, S_)
    assert_disagree(P3, T3, S_)


def fd_rot_energy_EL(Jfun, Xi, Xid, Xidd):
    """EL left side and Hessian of 1/2 Xi_dot^T B(Xi) Xi_dot for a numeric B."""
    L = lambda q, qd: 0.5 * qd @ Jfun(q) @ qd  # noqa: E731
    return euler_lagrange(L, Xi, Xid, Xidd)


def newton_euler(Xi, Xid, Xidd, Jd):
    """(generalized R_2^T(J Omega_dot + Omega x J Omega), body-frame J Omega_dot + ...),
    Omega(t) = R_2(Xi(t)) Xi_dot(t) along Xi(t) = Xi + t Xi_dot + t^2/2 Xi_ddot."""
    Om = lambda s: R2(*(Xi + s * Xid + 0.5 * s * s * Xidd)[:2]) @ (Xid + s * Xidd)  # noqa: E731
    O, Od = Om(0.0), central(Om, 1e-3)
    body = Jd * Od + np.cross(O, Jd * O)
    return R2(Xi[0], Xi[1]).T @ body, body


@pytest.mark.parametrize("key,idx,jfun", [
    ("(B3)", (PHU, THU, PSU), lambda prm: Ju(prm)),
    ("(A1)", (PHB, THB, PSB), lambda prm: M2p(prm)),
])
def test_B3_A1_rotational_blocks_disagree_with_fd_hessian(key, idx, jfun):
    """Rows/cols 4-6 of (B3) and (A1) vs the FD Hessian of 1/2 Omega^T J Omega in
    Euler rates (= R_2^T J R_2). The printed block equals R_2^-1 J R_2^-T except that
    its (6,6) entry lacks a further J_zz t_phi^2."""
    rng = np.random.default_rng(SEED + 2)
    names = [Q_NAMES[i] for i in idx]
    P_, T_, S_, NE_miss = [], [], [], []
    for t in truths():
        v = t.values()
        Jd = jfun(t.prm)
        Xi = np.array([t.q[i] for i in idx])
        Xid, Xidd = rng.uniform(-1, 1, 3), rng.uniform(-2, 2, 3)
        B = printed(key, v)[3:6, 3:6]
        R = R2(Xi[0], Xi[1])
        H = t.M_u_rot if key == "(B3)" else t.M_b_rot
        assert_agree(H, R.T @ np.diag(Jd) @ R, Jd.sum(), tol=FD_REL)
        Ri = np.linalg.inv(R)
        shape = Ri @ np.diag(Jd) @ Ri.T
        shape[2, 2] -= Jd[2] * np.tan(Xi[0]) ** 2
        assert_agree(B, shape, Jd.sum())
        P_.append(B), T_.append(H), S_.append(Jd.sum())
        # Newton-Euler: J Omega_dot + Omega x J Omega, mapped by R_2^T
        ne, _ = newton_euler(Xi, Xid, Xidd, Jd)
        el_true, _ = fd_rot_energy_EL(lambda x: R2(x[0], x[1]).T @ np.diag(Jd) @ R2(x[0], x[1]),
                                      Xi, Xid, Xidd)
        assert_agree(el_true, ne, Jd.sum(), tol=FD_REL)
        names_f, f = _compiled(key)

        def B_of(x):
            w = dict(v, **dict(zip(names, x)))
            return np.array(f(*[w[n] for n in names_f]), dtype=float)[3:6, 3:6]
        if len(P_) <= 10:   # the printed-energy EL is slower (lambdify inside FD loops)
            el_pr, _ = fd_rot_energy_EL(B_of, Xi, Xid, Xidd)
            NE_miss.append(np.linalg.norm(el_pr - ne))
    miss = [np.linalg.norm(p - h) for p, h in zip(P_, T_)]
    assert_disagree(miss, np.zeros(len(miss)), S_)
    # the Lagrangian built on the printed block does not reproduce Newton-Euler
    assert_disagree(NE_miss, np.zeros(len(NE_miss)), S_[:len(NE_miss)])


def test_A1_Mb23_disagrees_with_fd_hessian():
    """M_b,23 is printed with +a11 (c_phi s_theta)(...); R_1 M'_1 R_1^T has -a11. The other
    translational entries agree."""
    P_, T_, S_ = [], [], []
    for t in truths():
        p = printed("(A1)", t.values())[0:3, 0:3]
        R = R1(t.q[PHB], t.q[THB], t.q[PSB])
        for (i, j) in ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2)):
            assert_agree(p[i, j], t.M_b[i, j], t.prm["a11"])
        assert_agree(p[1, 2] - t.M_b[1, 2], -2 * t.prm["a11"] * R[1, 0] * R[2, 0], t.prm["a11"])
        P_.append(p[1, 2]), T_.append(t.M_b[1, 2]), S_.append(t.prm["a11"])
    assert_disagree(P_, T_, S_)


def test_A2_Db23_disagrees_with_R1_diag_b_R1T():
    """Same sign slip in D_b,23 (+b11). Inert for Table 1, which has b11 = 0."""
    P_, T_, S_ = [], [], []
    for t in truths():
        p = printed("(A2)", t.values())[0:3, 0:3]
        R = R1(t.q[PHB], t.q[THB], t.q[PSB])
        for (i, j) in ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2)):
            assert_agree(p[i, j], t.D_b[i, j], t.prm["b11"])
        assert_agree(p[1, 2] - t.D_b[1, 2], -2 * t.prm["b11"] * R[1, 0] * R[2, 0], t.prm["b11"])
        P_.append(p[1, 2]), T_.append(t.D_b[1, 2]), S_.append(t.prm["b11"])
    assert_disagree(P_, T_, S_)


def test_D14_D15_alpha_varphi_entries_disagree_with_fd():
    """(D15) dK/dalpha, dK/dvarphi and (D14) d/dt(dK/dalpha_dot), d/dt(dK/dvarphi_dot):
    alpha_dot appears where varphi_dot belongs (and vice versa for the c-terms)."""
    rows = {"(D15) dK/dalpha": [], "(D15) dK/dvarphi": [],
            "(D14) d/dt dK/dalpha_dot": [], "(D14) d/dt dK/dvarphi_dot": []}
    S_ = []
    for t in truths():
        v = t.values()
        d14, d15 = printed("(D14)", v), printed("(D15)", v)
        rows["(D15) dK/dalpha"].append(d15[0] - t.dKdq[AL])
        rows["(D15) dK/dvarphi"].append(d15[1] - t.dKdq[VP])
        rows["(D14) d/dt dK/dalpha_dot"].append(d14[3] - t.ddt_dK[AL])
        rows["(D14) d/dt dK/dvarphi_dot"].append(d14[4] - t.ddt_dK[VP])
        # size of the velocity-product terms the slips sit in
        S_.append(t.prm["m_u"] * t.prm["l"] * np.abs(t.qd[0:3]).sum()
                  * (abs(t.qd[AL]) + abs(t.qd[VP])))
    for name, miss in rows.items():
        frac, _ = frac_disagree(miss, S_)
        assert frac >= MOST, (name, frac)


def test_66_second_case_disagrees_with_uav_body_z_balance():
    """Near alpha = pi/2 the body-z Newton balance of the UAV,
    u1 - m_u g (e_z,u . z) - T (e_z,u . e_r) = m_u (e_z,u . r_u_ddot),
    gives T; the printed second case of (66) does not (its denominator
    c_alpha cos(psi_u - varphi) even vanishes at alpha = pi/2)."""
    rng = np.random.default_rng(SEED + 3)
    P_, T_ = [], []
    for t in truths():
        prm = t.prm
        m, g = prm["m_u"], prm["g"]
        a = PI / 2 - rng.uniform(0.002, 0.05)
        vp = rng.uniform(-PI, PI)
        Xi = np.array([rng.uniform(-0.4, 0.4), rng.uniform(-0.4, 0.4), rng.uniform(-PI, PI)])
        u1, T = rng.uniform(40, 120), rng.uniform(1, 40)
        Ru = R1(*Xi)
        er, ez = e_r(a, vp), Ru[:, 2]
        a_u = (Ru @ np.array([0, 0, u1]) - m * g * np.array([0, 0, 1.0]) - T * er) / m
        dw_u = ez @ a_u
        T_balance = (u1 - m * g * ez[2] - m * dw_u) / (ez @ er)
        assert abs(T_balance - T) < 1e-9 * T
        v = dict(prm, alpha=a, varphi=vp, phi_u=Xi[0], theta_u=Xi[1], psi_u=Xi[2], u1=u1,
                 dw_u=dw_u, u_b=0.0, du_b=0.0, Dp_b_11=0.0, psi_b=0.0)
        P_.append(printed("(66)", v)[1]), T_.append(T)
    assert_disagree(P_, T_, T_)


def test_62_printed_fails_round_trip_and_intended_passes():
    """U_C = R_1(phi, theta, psi)[0, 0, u1]; (62) should return (u1, phi, theta)."""
    rng = np.random.default_rng(SEED + 4)
    bad_phi, bad_theta = [], []
    for _ in range(N_STATES):
        u1 = rng.uniform(20, 120)
        phi, theta, psi = rng.uniform(-0.7, 0.7), rng.uniform(-0.7, 0.7), rng.uniform(-PI, PI)
        uc = R1(phi, theta, psi) @ np.array([0, 0, u1])
        v = dict(u_xc=uc[0], u_yc=uc[1], u_zc=uc[2], psi_c=psi)
        assert np.allclose(printed("(62) intended", v), [u1, phi, theta], atol=1e-12)
        with np.errstate(invalid="ignore"):
            p = printed("(62)", v)
        assert abs(p[0] - u1) < 1e-12 * u1          # the magnitude is right
        bad_phi.append(not abs(p[1] - phi) < DISAGREE_REL)
        bad_theta.append(not abs(p[2] - theta) < DISAGREE_REL)   # NaN counts as bad
    assert np.mean(bad_phi) >= MOST and np.mean(bad_theta) >= MOST


def test_13_tilt_angles_vs_surface_normal():
    """Extra: the buoy tangent to the surface (Assumption 2, (67)) with yaw 0 has
    R_1(phi, theta, 0) e_z parallel to (-zeta_x, -zeta_y, 1), i.e. tan phi = zeta_y and
    tan theta = -zeta_x c_phi (zeta of (11), gradient by finite differences).
    The printed phi_w agrees; the printed theta_w = atan(+zeta_x) has the wrong sign."""
    rng = np.random.default_rng(SEED + 5)
    for _ in range(N_STATES):
        A, w, psw, sig = rng.uniform(0.1, 1.0), rng.uniform(0.6, 1.6), rng.uniform(-PI, PI), \
            rng.uniform(-PI, PI)
        g, tt, x, y = 9.81, rng.uniform(0, 20), rng.uniform(-20, 20), rng.uniform(-20, 20)
        k = w ** 2 / g
        zeta = lambda x, y: A * np.sin(-k * x * np.cos(psw) - k * y * np.sin(psw) + w * tt + sig)  # noqa: E731,E501
        zx = central(lambda s: zeta(x + s, y), 1e-3)
        zy = central(lambda s: zeta(x, y + s), 1e-3)
        phi_t = np.arctan(zy)
        theta_t = np.arctan(-zx * np.cos(phi_t))
        n = np.array([-zx, -zy, 1.0])
        assert np.allclose(np.cross(R1(phi_t, theta_t, 0.0)[:, 2], n), 0, atol=1e-10)
        v = dict(A_1=A, omega_1=w, psi_w1=psw, sigma_1=sig, g=g, t=tt, xw=x, yw=y)
        phi_w, theta_w = printed("(13)", v)
        assert abs(phi_w - phi_t) < 1e-9
        if abs(theta_t) > 1e-3:
            assert np.sign(theta_w) == -np.sign(theta_t)
            tilt_err = np.arccos(np.clip(R1(phi_w, theta_w, 0.0)[:, 2] @ n / np.linalg.norm(n),
                                         -1, 1))
            assert tilt_err > 1e-3


# =====================================================================================
# Issue 16: errata found by the new checks, each confirmed here by its own numpy path
# =====================================================================================
def _e_basis(a, f):
    """[e_r, e_alpha, e_varphi] of Fig. 2 (columns), numpy."""
    return np.array([[np.cos(a) * np.cos(f), -np.sin(a) * np.cos(f), -np.sin(f)],
                     [np.cos(a) * np.sin(f), -np.sin(a) * np.sin(f), np.cos(f)],
                     [np.sin(a), np.cos(a), 0.0]])


def test_C6_C7c_third_rows_disagree_with_finite_differences():
    """(C6) row 3 and (C7c) row 3 against central differences of e_varphi(t) and r(t) e_r(t)."""
    rng = np.random.default_rng(SEED + 16)
    miss6, miss7 = [], []
    for _ in range(N_STATES):
        a, f, r = rng.uniform(-1.2, 1.2), rng.uniform(-PI, PI), rng.uniform(1, 7)
        ad, fd, rd, add, fdd, rdd = rng.uniform(-1, 1, 6)
        path = lambda s: (a + ad * s + add * s * s / 2, f + fd * s + fdd * s * s / 2,  # noqa: E731
                          r + rd * s + rdd * s * s / 2)
        B = _e_basis(a, f)
        de_vp = central(lambda s: _e_basis(*path(s)[:2])[:, 2], 1e-3)
        acc = second(lambda s: path(s)[2] * _e_basis(*path(s)[:2])[:, 0], 1e-3)
        v = dict(alpha=a, varphi=f, r=r, alpha_d=ad, varphi_d=fd, r_d=rd, alpha_dd=add, varphi_dd=fdd, r_dd=rdd)
        c6 = printed("(C6)", {k: v[k] for k in _compiled("(C6)")[0]})
        c7 = printed("(C7c)", {k: v[k] for k in _compiled("(C7c)")[0]})
        truth6, truth7 = B.T @ de_vp, B.T @ acc
        assert np.allclose(c6[2, [0, 2]], truth6[[0, 2]], atol=1e-7)      # the other entries agree
        assert np.allclose(c7[:2], truth7[:2], atol=1e-6)
        assert abs(np.sin(a) * fd - truth6[1]) < 1e-7                       # the corrected entry
        assert abs(r * fdd * np.cos(a) + 2 * rd * fd * np.cos(a) - 2 * r * ad * fd * np.sin(a) - truth7[2]) < 1e-6
        miss6.append(abs(c6[2, 1] - truth6[1]))
        miss7.append(abs(c7[2] - truth7[2]))
    assert np.mean(np.array(miss6) > DISAGREE_REL) >= MOST
    assert np.mean(np.array(miss7) > DISAGREE_REL) >= MOST


def _omega_body(Rfun, angles, rates, h=1e-6):
    """Body angular velocity vee(R^T dR/dt) by central differences along angles + rates t."""
    R = Rfun(*angles)
    dR = (Rfun(*(angles + h * rates)) - Rfun(*(angles - h * rates))) / (2 * h)
    return vee(R.T @ dR)


def test_D16_tau_6_to_11_disagree_with_virtual_work():
    """tau_6-8 = tau_2,u and tau_9-11 = tau_2,b (text after (D16)) are moments (in B_u, in W), not the
    generalized forces on the Euler angles: those are the virtual powers Omega(e_k) . tau, with Omega from
    R_1^T R_1_dot (no R_2 used)."""
    rng = np.random.default_rng(SEED + 17)
    names, _ = _compiled("(D16) tau_6-11")
    bad = []
    for _ in range(N_STATES):
        v = {n: rng.uniform(-1, 1) for n in names}
        v.update(alpha=rng.uniform(-1.2, 1.2), varphi=rng.uniform(-PI, PI), T=rng.uniform(1, 60),
                 g=9.81, rho_w=1000.0, Upsilon_im=rng.uniform(0.01, 0.05),
                 phi_u=rng.uniform(-0.6, 0.6), theta_u=rng.uniform(-0.6, 0.6), psi_u=rng.uniform(-PI, PI),
                 phi_b=rng.uniform(-0.5, 0.5), theta_b=rng.uniform(-0.5, 0.5), psi_b=rng.uniform(-PI, PI))
        tau = printed("(D16) tau_6-11", v)
        ang_u = np.array([v["phi_u"], v["theta_u"], v["psi_u"]])
        ang_b = np.array([v["phi_b"], v["theta_b"], v["psi_b"]])
        Q = np.empty(6)
        for k in range(3):
            e = np.eye(3)[k]
            Q[k] = _omega_body(R1, ang_u, e) @ tau[:3]                      # tau_2,u in B_u
            Q[3 + k] = (R1(*ang_b) @ _omega_body(R1, ang_b, e)) @ tau[3:]   # tau_2,b in W
        # the corrected form R_2^T tau_2,u, R_2^T R_1^T tau_2,b agrees
        fixed = np.concatenate([R2(*ang_u[:2]).T @ tau[:3], R2(*ang_b[:2]).T @ R1(*ang_b).T @ tau[3:]])
        assert np.allclose(fixed, Q, atol=1e-6 * max(1, np.abs(Q).max()))
        bad.append(np.abs(tau - Q).max() > DISAGREE_REL * max(1, np.abs(Q).max()))
    assert np.mean(bad) >= MOST


def test_17_18_rotational_coriolis_lacks_added_inertia():
    """(17) with (18) in B_b against the finite-difference Euler-Lagrange rows of the buoy's kinetic
    energy (buoy angle rates on), mapped to B_b by [R_1^T; R_2^-T]: rows 1-3 agree, rows 4-6 miss
    omega x (a_2 omega) (C'_2,b of (18) has J_b, not J_b + a_2,b)."""
    rng = np.random.default_rng(SEED + 18)
    names, _ = _compiled("(17)-(18)")
    bad = []
    for _ in range(N_STATES // 2):
        prm, q12, qd12, qdd12, _ex = random_state(rng)
        q, qd, qdd = q12[:11], qd12[:11].copy(), qdd12[:11]
        qd[PHB:PSB + 1] = rng.uniform(-1, 1, 3)
        L = lambda q, qd: K_buoy_trans(q, qd, prm) + K_buoy_rot(q, qd, prm)  # noqa: E731
        EL, _M = euler_lagrange(L, q, qd, qdd)
        Rb, R2b = R1(q[PHB], q[THB], q[PSB]), R2(q[PHB], q[THB])
        truth = np.concatenate([Rb.T @ EL[0:3], np.linalg.solve(R2b.T, EL[PHB:PSB + 1])])

        def nu_of(s):
            qs, qds = q + qd * s + qdd * s * s / 2, qd + qdd * s
            return np.concatenate([R1(qs[PHB], qs[THB], qs[PSB]).T @ qds[0:3], R2(qs[PHB], qs[THB]) @ qds[PHB:PSB + 1]])
        nu, dnu = nu_of(0.0), central(nu_of, 1e-3)
        v = {**prm, **dict(zip(("u_b", "v_b", "w_b", "p_b", "q_b", "rr_b"), nu)),
             **dict(zip(("du_b", "dv_b", "dw_b", "dp_b", "dq_b", "drr_b"), dnu))}
        pr = printed("(17)-(18)", {n: v[n] for n in names})
        scale = max(1.0, np.abs(truth).max())
        assert np.allclose(pr[:3], truth[:3], atol=1e-6 * scale)
        a2 = np.array([prm["a44"], prm["a55"], prm["a66"]])
        w = nu[3:]
        assert np.allclose(pr[3:] + np.cross(w, a2 * w), truth[3:], atol=1e-6 * scale)
        bad.append(np.abs(pr[3:] - truth[3:]).max() > 100 * 1e-6 * scale)   # 100 x the FD error above
    assert np.mean(bad) >= MOST


# =====================================================================================
# Errata at the derivation's generality (buoy angle rates, every generalized force), issue 16
# =====================================================================================
def _state_with_buoy_rates(rng, which=(PHB, THB, PSB)):
    """A random state whose buoy angle rates ``which`` are nonzero (the others zero)."""
    prm, q12, qd12, qdd12, ex = random_state(rng)
    for k in which:
        qd12[k] = rng.uniform(0.3, 1.0) * rng.choice([-1, 1])
    return Truth(prm, q12, qd12, qdd12, ex)


def _Mb_dot_rb(t):
    """M_b_dot r_b_dot with M_b = R_1 M'_1 R_1^T (numpy), differenced along the buoy angle rates."""
    M = lambda s: M_b_numpy(t.q + s * t.qd, t.prm)   # noqa: E731
    return central(M, 1e-3) @ t.qd[0:3]


@lru_cache(maxsize=None)
def truths_with_rates(which: tuple) -> tuple[Truth, ...]:
    rng = np.random.default_rng(SEED + 100 + sum(which))
    return tuple(_state_with_buoy_rates(rng, which) for _ in range(N_STATES // 3))


def _force_scale(t):
    return max(torque_scale(t), np.abs(_Mb_dot_rb(t)).max())


def test_41_with_psi_b_rates_misses_the_yaw_rate_terms_of_M_b_dot():
    """(40) q_ddot + (41) q_dot + (43) against the finite-difference Euler-Lagrange rows 1-5 with
    psi_b_dot free: the rows x_b, y_b, z_b miss M_b_dot r_b_dot (M_b turning with the buoy's yaw)."""
    P_, T_, S_ = [], [], []
    for t in truths_with_rates((PSB,)):
        v = t.values()
        lhs = printed("(40)", v) @ t.qdd[0:5] + printed("(41)", v) @ t.qd[0:5] + printed("(43)", v)
        miss = np.concatenate([_Mb_dot_rb(t), np.zeros(2)])
        assert_agree(lhs + miss, t.EL[0:5], _force_scale(t))
        P_.append(lhs[0:3]), T_.append(t.EL[0:3]), S_.append([_force_scale(t)] * 3)
    frac, _ = frac_disagree(np.array(P_) - np.array(T_), np.array(S_))
    assert frac >= MOST * 2 / 3      # the z row misses only through psi_b: at least x and y


@pytest.mark.parametrize("row,key", [(XB, "(45a)"), (YB, "(45b)"), (ZB, "(45c)")])
def test_45abc_with_buoy_angle_rates_miss_M_b_dot_r_b_dot(row, key):
    """(45a)-(45c) against the finite-difference Lagrangian with phi_b, theta_b, psi_b rates free: the
    miss is the row of M_b_dot r_b_dot, differenced numerically from R_1 M'_1 R_1^T."""
    P_, T_, S_ = [], [], []
    for t in truths_with_rates((PHB, THB, PSB)):
        truth = t.EL[row] - (t.Q_thrust + t.Q_buoyancy + t.Q_damp)[row]
        pr = printed(key, t.values())
        assert_agree(pr + _Mb_dot_rb(t)[row], truth, _force_scale(t))
        P_.append(pr), T_.append(truth), S_.append(_force_scale(t))
    assert_disagree(P_, T_, S_)


def test_23_half_M_dot_eta_dot_is_not_the_buoys_coriolis_term():
    """(23)'s C_b eta_dot = 1/2 M_b_dot eta_dot, with M_b the FD Hessian of the buoy's kinetic energy,
    against its Euler-Lagrange rows at eta_ddot = 0: M_b_dot eta_dot - 1/2 d(eta_dot^T M_b eta_dot)/d eta."""
    buoy = [XB, YB, ZB, PHB, THB, PSB]
    P_, T_, S_ = [], [], []
    for t in truths_with_rates((PHB, THB, PSB)):
        L = lambda q, qd: K_buoy_trans(q, qd, t.prm) + K_buoy_rot(q, qd, t.prm)   # noqa: E731
        EL, _ = euler_lagrange(L, t.q, t.qd, np.zeros(11))
        truth = EL[buoy]
        Mb = lambda s: hess_qd(L, t.q + s * t.qd, t.qd)[np.ix_(buoy, buoy)]   # noqa: E731
        Md = central(Mb, 1e-3)
        pr = 0.5 * Md @ t.qd[buoy]
        grad = 2 * grad_q(L, t.q, t.qd)[buoy]                      # d(eta_dot^T M_b eta_dot)/d eta = 2 dK/d eta
        scale = max(1.0, np.abs(truth).max())
        assert_agree(Md @ t.qd[buoy] - 0.5 * grad, truth, scale)
        P_.append(pr), T_.append(truth), S_.append([scale] * 6)
    frac, _ = frac_disagree(np.array(P_) - np.array(T_), np.array(S_))
    assert frac >= MOST


def test_44_against_every_generalized_force_on_rows_1_to_5():
    """tau_1-5 of (44) against the virtual work of thrust, buoyancy and the tether (taut: the tether does no
    work on rows 1-5): tau_3 lacks rho_w g Upsilon_im and tau_5 the factor c_alpha."""
    miss3, miss5 = [], []
    for t in truths():
        er = e_r(t.q[AL], t.q[VP])
        J_u = jac(lambda q: r_u_of(q, t.prm), t.q)
        J_b = jac(lambda q: r_b_of(q, t.prm), t.q)
        Q_tether = (J_b.T - J_u.T) @ (t.ex["T"] * er)
        truth = (t.Q_thrust + t.Q_buoyancy + Q_tether)[0:5]
        pr = printed("(44)", t.values())
        buoy = t.prm["rho_w"] * t.prm["g"] * t.ex["Upsilon_im"]
        fixed = pr + np.array([0, 0, buoy, 0, (ca_(t) - 1) * pr[VP]])
        assert_agree(fixed, truth, torque_scale(t))
        assert_agree(pr[0:2], truth[0:2], torque_scale(t))
        miss3.append(abs(pr[2] - truth[2]) / buoy), miss5.append(abs(pr[4] - truth[4]) / (t.prm["l"] * abs(t.u_vp)))
    assert min(miss3) > 0.99                                     # the whole buoyancy is missing
    assert np.mean(np.array(miss5) > DISAGREE_REL) >= MOST


def test_56_with_a_turning_buoy_du_b_is_not_the_rate_of_u_b():
    """(56) against the finite-difference rows of the taut system ((55)'s rows, r = l) with psi_b_dot free:
    with du_b, dv_b the components of R_z^T r_b_ddot it agrees; with the rates of u_b, v_b = R_z^T r_b_dot
    (differenced along the motion) it misses psi_b_dot (-v_b, u_b)."""
    P_, T_, S_ = [], [], []
    for t in truths_with_rates((PSB,)):
        v = t.values()
        l, ps, psd = t.prm["l"], t.q[PSB], t.qd[PSB]
        q, qd, qdd = t.q12.copy(), t.qd12.copy(), t.qdd12.copy()
        q[RR], qd[RR], qdd[RR] = l, 0.0, 0.0
        EL, _ = euler_lagrange(t.L, q, qd, qdd, h=HQ)
        er = e_r(q[AL], q[VP])
        Q_r = jac(lambda q: r_u_of(q, t.prm), q)[:, RR] @ (t.F - t.ex["T"] * er) \
            + jac(lambda q: r_b_of(q, t.prm), q)[:, RR] @ (t.ex["T"] * er)
        truth = np.array([EL[RR] - Q_r, t.EL[AL] - t.Q_thrust[AL], (t.EL[VP] - t.Q_thrust[VP]) / ca_(t)])
        U = np.array([t.u_r, t.u_al, t.u_vp])

        def residual(du, dv):
            w = dict(v, du_b=du, dv_b=dv)
            return (printed("(56) M_cp", w) @ np.array([du, t.qdd[AL], t.qdd[VP]]) + np.array([t.ex["T"], 0, 0])
                    - printed("(56) H_cp", w) - printed("(56) b_cp", w) @ U)
        a_yaw = Rz(ps).T @ t.qdd[0:3]                                       # R_z^T r_b_ddot
        uv = lambda s: (Rz(ps + s * psd).T @ (t.qd[0:3] + s * t.qdd[0:3]))[0:2]   # noqa: E731
        rate = central(uv, 1e-3)                                            # d/dt [u_b, v_b]
        assert_agree(residual(a_yaw[0], a_yaw[1]), truth, torque_scale(t))
        P_.append(residual(rate[0], rate[1])), T_.append(truth), S_.append([torque_scale(t)] * 3)
    frac, _ = frac_disagree(np.array(P_) - np.array(T_), np.array(S_))
    assert frac >= MOST * 2 / 3


def _normal_angle(phi, theta, psi, n):
    """Angle between the body z-axis of R_1(phi, theta, psi) and the surface normal n (both upward)."""
    return np.arcsin(min(1.0, np.linalg.norm(np.cross(R1(phi, theta, psi)[:, 2], n)) / np.linalg.norm(n)))


def test_67_tilt_at_the_buoys_heading_vs_surface_normal():
    """(67) phi_b, theta_b = (13) at the buoy: with heading psi_b the body z-axis of R_1(phi_b, theta_b, psi_b)
    is off the surface normal (gradient of (11) by finite differences); the erratum's angles, built from the
    slopes along and across the hull, put it on the normal."""
    rng = np.random.default_rng(SEED + 67)
    off = []
    for _ in range(N_STATES):
        A, w, psw, sig = rng.uniform(0.1, 1.0), rng.uniform(0.6, 1.6), rng.uniform(-PI, PI), rng.uniform(-PI, PI)
        g, tt, x, y, psb = 9.81, rng.uniform(0, 20), rng.uniform(-20, 20), rng.uniform(-20, 20), rng.uniform(-PI, PI)
        k = w ** 2 / g
        zeta = lambda x, y: A * np.sin(-k * x * np.cos(psw) - k * y * np.sin(psw) + w * tt + sig)  # noqa: E731
        zx, zy = central(lambda s: zeta(x + s, y), 1e-3), central(lambda s: zeta(x, y + s), 1e-3)
        n = np.array([-zx, -zy, 1.0])
        v = dict(A_1=A, omega_1=w, psi_w1=psw, sigma_1=sig, g=g, t=tt, x_b=x, y_b=y)
        phi_p, theta_p = printed("(67)", v)
        along, across = np.cos(psb) * zx + np.sin(psb) * zy, np.cos(psb) * zy - np.sin(psb) * zx
        phi_f = np.arctan(across)
        theta_f = np.arctan(-np.cos(phi_f) * along)
        assert _normal_angle(phi_f, theta_f, psb, n) < 1e-9
        off.append(_normal_angle(phi_p, theta_p, psb, n) > 1e-3 * np.arctan(np.hypot(zx, zy)))
    assert np.mean(off) >= MOST


def test_21_rotational_rows_take_a_moment_where_a_generalized_force_belongs():
    """(21) with its placeholders fed numpy values (M_b: FD Hessian of the buoy's kinetic energy, C_b eta_dot:
    its Euler-Lagrange rows at eta_ddot = 0, D_b: R_1 b_1 R_1^T and R_2^T b_2 R_2) against the buoy's rows by
    virtual work (tether at the hinge, buoyancy, damping): rows 1-3 agree; rows 4-6 take tau_2,b where the
    virtual powers Omega(e_k) . tau_2,b (Omega from R_1^T R_1_dot) belong."""
    rng = np.random.default_rng(SEED + 21)
    names, _ = _compiled("(21)")
    buoy = [XB, YB, ZB, PHB, THB, PSB]
    bad = []
    for _ in range(N_STATES // 3):
        prm, q12, qd12, qdd12, ex = random_state(rng)
        q, qd, qdd = q12[:11], qd12[:11].copy(), qdd12[:11]
        qd[PHB:PSB + 1] = rng.uniform(-1, 1, 3)
        prm = dict(prm, x_GB=rng.uniform(-0.1, 0.1), y_GB=rng.uniform(-0.1, 0.1), z_GB=rng.uniform(0.0, 0.1),
                   x_GH_b=rng.uniform(0.2, 0.5), y_GH_b=rng.uniform(-0.1, 0.1), z_GH_b=rng.uniform(-0.1, 0.1))
        L = lambda q, qd: K_buoy_trans(q, qd, prm) + K_buoy_rot(q, qd, prm)  # noqa: E731
        EL, H = euler_lagrange(L, q, qd, qdd)
        Cb, _ = euler_lagrange(L, q, qd, np.zeros(11))
        ang = q[PHB:PSB + 1]
        R, R2b = R1(*ang), R2(ang[0], ang[1])
        Db = np.zeros((6, 6))
        Db[:3, :3] = D_b_numpy(q, prm)
        Db[3:, 3:] = R2b.T @ np.diag([prm["b44"], prm["b55"], prm["b66"]]) @ R2b
        Mb = H[np.ix_(buoy, buoy)]
        er, T, Ups = e_r(q[AL], q[VP]), ex["T"], ex["Upsilon_im"]
        F_B = np.array([0, 0, prm["rho_w"] * prm["g"] * Ups])
        r_GB = np.array([prm["x_GB"], prm["y_GB"], prm["z_GB"]])
        r_GH = R @ np.array([prm["x_GH_b"], prm["y_GH_b"], prm["z_GH_b"]])
        tau2 = np.cross(r_GB, F_B) + np.cross(r_GH, T * er)            # the moment in W of (22)
        eta_t = np.concatenate([ex["xt"], qd[PHB:PSB + 1]])
        Q_rot = np.array([(R @ _omega_body(R1, ang, np.eye(3)[k])) @ tau2 for k in range(3)])
        truth = EL[buoy] + Db @ eta_t + np.array([0, 0, prm["m_b"] * prm["g"], 0, 0, 0]) \
            - np.concatenate([T * er + F_B, Q_rot])
        v = {**prm, "T": T, "Upsilon_im": Ups, "alpha": q[AL], "varphi": q[VP],
             **{f"{n}_dd": qdd[i] for n, i in zip(("x_b", "y_b", "z_b", "phi_b", "theta_b", "psi_b"), buoy)},
             **{f"{n}_d": qd[i] for n, i in zip(("phi_b", "theta_b", "psi_b"), buoy[3:])},
             **dict(zip(("phi_b", "theta_b", "psi_b"), ang)), **dict(zip(("xt_b_d", "yt_b_d", "zt_b_d"), ex["xt"])),
             **{f"Cb_eta{i + 1}": Cb[k] for i, k in enumerate(buoy)}}
        for i in range(6):
            for j in range(i, 6):
                v[f"M_b_{i + 1}{j + 1}"], v[f"D_b_{i + 1}{j + 1}"] = Mb[i, j], Db[i, j]
        pr = printed("(21)", {n: v[n] for n in names})
        scale = max(1.0, np.abs(truth).max())
        assert np.allclose(pr[:3], truth[:3], atol=1e-6 * scale)
        assert np.allclose(pr[3:] + tau2 - Q_rot, truth[3:], atol=1e-6 * scale)
        bad.append(np.abs(pr[3:] - truth[3:]).max() > 100 * 1e-6 * scale)
    assert np.mean(bad) >= MOST
