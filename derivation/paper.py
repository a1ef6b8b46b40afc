"""The paper's printed equations, transcribed as SymPy expressions.

Source: "Three-Dimensional Modeling and Control of a Tethered UAV-Buoy System"
(text copy with LaTeX in shared/paper/). Every entry reproduces the equation
*as printed*, apparent mistakes included: a separate, independent derivation
is compared with these entries to produce the errata list. Nothing here is
corrected. Where the text copy is garbled, the most plausible reading is used
and the entry's ``note`` says so.

Conventions
-----------
* Symbols come from :mod:`derivation.symbols`; symbols the model does not
  define (matrix-entry placeholders, relative velocities, controller signals,
  ...) are defined once below.
* A scalar equation ``LHS = RHS`` is stored as the residual ``LHS - RHS``.
  A definition ``X = expr`` is stored as ``expr``. Vectors are column
  ``sp.Matrix`` objects.
* ``u_x, u_y, u_z`` are replaced by the printed (25) and ``u_r, u_alpha,
  u_varphi`` by the printed (C8), so equations are written in ``u1`` and the
  UAV angles.
* Coupled-model equations keep the entries of M_b, D_b, M_u symbolic through
  the placeholders ``Mb``, ``Db``, ``Mu`` (symmetric: ``Mb[(j, i)] is
  Mb[(i, j)]``). ``MB_EXPLICIT`` etc. map them to the printed Appendix A/B
  entries.
"""
from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from .symbols import (
    U_1,
    A_w,
    P,
    T,
    alpha,
    alpha_d,
    alpha_dd,
    omega_w,
    phi_b,
    phi_b_d,
    phi_b_dd,
    phi_u,
    phi_u_d,
    psi_1,
    psi_b,
    psi_b_d,
    psi_b_dd,
    psi_u,
    psi_u_d,
    psi_w,
    r,
    r_d,
    r_dd,
    sigma_w,
    t,
    theta_b,
    theta_b_d,
    theta_b_dd,
    theta_u,
    theta_u_d,
    u1,
    u2,
    u3,
    u4,
    u_wd,
    v_wd,
    varphi,
    varphi_d,
    varphi_dd,
    x_b,
    x_b_d,
    x_b_dd,
    y_b,
    y_b_d,
    y_b_dd,
    z_b,
    z_b_d,
    z_b_dd,
)

sin, cos, tan = sp.sin, sp.cos, sp.tan


@dataclass(frozen=True)
class Printed:
    label: str            # equation number as printed, e.g. "(45e)"
    expr: sp.Expr | sp.Matrix
    note: str = ""        # how it was read / put into this form


# --------------------------------------------------------------------------
# Symbols not defined in derivation.symbols
# --------------------------------------------------------------------------
def _real(name: str) -> sp.Symbol:
    return sp.Symbol(name, real=True)


def _sym_placeholders(prefix: str) -> dict[tuple[int, int], sp.Symbol]:
    """Entries of a symmetric 6x6 matrix; (i, j) and (j, i) share one symbol."""
    upper = {(i, j): _real(f"{prefix}_{i}{j}") for i in range(1, 7) for j in range(i, 7)}
    return {(i, j): upper[(min(i, j), max(i, j))] for i in range(1, 7) for j in range(1, 7)}


Mb = _sym_placeholders("M_b")   # entries of M_b, (23)/(A1)
Db = _sym_placeholders("D_b")   # entries of D_b, (23)/(A2)
Mu = _sym_placeholders("M_u")   # entries of M_u, (B3)

# relative buoy velocities x~_b, y~_b, z~_b of (21)/(45)
xt_b_d, yt_b_d, zt_b_d = _real("xt_b_d"), _real("yt_b_d"), _real("zt_b_d")
Upsilon_im = _real("Upsilon_im")          # immersed volume of the buoy
u_b = _real("u_b")                        # buoy surge velocity
du_b, dv_b = _real("du_b"), _real("dv_b")  # buoy body-frame surge/sway accelerations
dw_u = _real("dw_u")                      # UAV body-frame heave acceleration
Dp_b_11 = _real("Dp_b_11")                # D'_{b,11} of (66)
xw, yw, zw = _real("xw"), _real("yw"), _real("zw")  # point of the water model
V, psi_V = _real("V"), _real("psi_V")     # buoy surface speed and its direction (33)
zbar_u, rbar = _real("zbar_u"), _real("rbar")        # setpoints of (46)
u_xc, u_yc, u_zc, psi_c = (_real(n) for n in ("u_xc", "u_yc", "u_zc", "psi_c"))

# body-frame velocities of the buoy in (17)-(18): nu_b = [u_b, v_b, w_b, p_b, q_b, r_b] and
# their rates (the printed r_b of (18) is the yaw rate, named rr_b here: r_b is the position)
v_b, w_b, p_b, q_b, rr_b = (_real(n) for n in ("v_b", "w_b", "p_b", "q_b", "rr_b"))
dw_b, dp_b, dq_b, drr_b = (_real(n) for n in ("dw_b", "dp_b", "dq_b", "drr_b"))
NU_B = (u_b, v_b, w_b, p_b, q_b, rr_b)
# r_dot, r_ddot of (10a), (10b), (C11) on (e_r, e_alpha, e_varphi): placeholders for (C7b), (C7c)
RD_W = tuple(_real(f"rd_W{i}") for i in (1, 2, 3))
RDD_W = tuple(_real(f"rdd_W{i}") for i in (1, 2, 3))
DNU_B = (du_b, dv_b, dw_b, dp_b, dq_b, drr_b)

EXTRA_SYMBOLS = (
    tuple(dict.fromkeys(list(Mb.values()) + list(Db.values()) + list(Mu.values())))
    + (xt_b_d, yt_b_d, zt_b_d, Upsilon_im, u_b, du_b, dv_b, dw_u, Dp_b_11,
       xw, yw, zw, V, psi_V, zbar_u, rbar, u_xc, u_yc, u_zc, psi_c,
       v_b, w_b, p_b, q_b, rr_b, dw_b, dp_b, dq_b, drr_b, *RD_W, *RDD_W)
)

m_u, m_b, l, g, rho_w = P["m_u"], P["m_b"], P["l"], P["g"], P["rho_w"]


# --------------------------------------------------------------------------
# Rotations (1)-(3), (C4), (C5), (5)
# --------------------------------------------------------------------------
def R1(phi, theta, psi) -> sp.Matrix:
    """(1): translational velocity transform, body frame -> W."""
    cf, sf, ct, st, cp, s_p = cos(phi), sin(phi), cos(theta), sin(theta), cos(psi), sin(psi)
    return sp.Matrix([
        [ct * cp - sf * st * s_p, -cf * s_p, st * cp + sf * ct * s_p],
        [ct * s_p + sf * st * cp, cf * cp, st * s_p - sf * ct * cp],
        [-cf * st, sf, cf * ct],
    ])


def R2(phi, theta) -> sp.Matrix:
    """(2): Euler-angle rates -> body angular velocity."""
    return sp.Matrix([
        [cos(theta), 0, -cos(phi) * sin(theta)],
        [0, 1, sin(phi)],
        [sin(theta), 0, cos(phi) * cos(theta)],
    ])


def Rz(psi) -> sp.Matrix:
    """(3): yaw-only rotation."""
    return sp.Matrix([[cos(psi), -sin(psi), 0], [sin(psi), cos(psi), 0], [0, 0, 1]])


def R_alpha(a) -> sp.Matrix:
    """(C4), as printed (its determinant is -1)."""
    return sp.Matrix([[cos(a), -sin(a), 0], [0, 0, 1], [sin(a), cos(a), 0]])


def R_varphi(f) -> sp.Matrix:
    """(C5)."""
    return sp.Matrix([[cos(f), -sin(f), 0], [sin(f), cos(f), 0], [0, 0, 1]])


def R_S2C(a, f) -> sp.Matrix:
    """(5), the printed expanded matrix (not the product)."""
    ca, sa, cf, sf = cos(a), sin(a), cos(f), sin(f)
    return sp.Matrix([
        [ca * cf, -sa * cf, -sf],
        [ca * sf, -sa * sf, cf],
        [sa, ca, 0],
    ])


# shorthand used throughout
ca, sa, cf, sf = cos(alpha), sin(alpha), cos(varphi), sin(varphi)
RS = R_S2C(alpha, varphi)
R1u = R1(phi_u, theta_u, psi_u)
R2u = R2(phi_u, theta_u)

# (25): thrust in W
_X = sin(theta_u) * cos(psi_u) + sin(phi_u) * cos(theta_u) * sin(psi_u)
_Y = sin(theta_u) * sin(psi_u) - sin(phi_u) * cos(theta_u) * cos(psi_u)
_Z = cos(phi_u) * cos(theta_u)
u_x, u_y, u_z = u1 * _X, u1 * _Y, u1 * _Z

# (C8): thrust in W'
u_r = u1 * (ca * cf * _X + ca * sf * _Y + sa * _Z)
u_al = u1 * (-sa * cf * _X - sa * sf * _Y + ca * _Z)
u_vp = u1 * (-sf * _X + cf * _Y)


def _inverse(M: sp.Matrix) -> sp.Matrix:
    """M^-1 as adj(M) / det(M) by Berkowitz's division-free expansion: the same matrix as ``M.inv()``,
    without its pivot and invertibility tests (zero-equivalence checks: 2 of this module's 3 s at import)."""
    return M.adjugate(method="berkowitz") / M.det(method="berkowitz")


# --------------------------------------------------------------------------
# Appendix A/B: M_b, D_b, M_u
# --------------------------------------------------------------------------
def _sym6(entries: dict[tuple[int, int], sp.Expr]) -> sp.Matrix:
    """6x6 symmetric matrix from the printed (upper) entries; others zero."""
    M = sp.zeros(6, 6)
    for (i, j), e in entries.items():
        M[i - 1, j - 1] = e
        M[j - 1, i - 1] = e
    return M


def _buoy_entries(k1, k2, k3, base, I4, I5, I6):
    """Printed pattern of (A1) (k = a_ii, base = m_b, I4 = J_xx + a44, ...).

    (A2) repeats it with k = b_ii, base = 0, I = b44, b55, b66; the printed
    (A2) terms are listed in another order but are the same products.
    """
    cF, sF, cT, sT, cP, sP = (cos(phi_b), sin(phi_b), cos(theta_b), sin(theta_b),
                              cos(psi_b), sin(psi_b))
    tF = tan(phi_b)
    e = {
        (1, 1): base + k1 * (cT * cP - sF * sT * sP) ** 2 + k2 * (cF * sP) ** 2
        + k3 * (sT * cP + sF * cT * sP) ** 2,
        (2, 2): base + k1 * (cT * sP + sF * sT * cP) ** 2 + k2 * (cF * cP) ** 2
        + k3 * (sT * sP - sF * cT * cP) ** 2,
        (3, 3): base + k1 * (cF * sT) ** 2 + k2 * sF ** 2 + k3 * (cF * cT) ** 2,
        (1, 2): -k2 * (cF ** 2 * sP * cP)
        + k1 * (cT * sP + sF * sT * cP) * (cT * cP - sF * sT * sP)
        + k3 * (sT * cP + sF * cT * sP) * (sT * sP - sF * cT * cP),
        (1, 3): -k1 * (cF * sT) * (cT * cP - sF * sT * sP)
        - k2 * (cF * sP * sF)
        + k3 * (cF * cT) * (sT * cP + sF * cT * sP),
        # printed with +k1 (the (1,3) entry has -k1 for the same factor)
        (2, 3): k1 * (cF * sT) * (cT * sP + sF * sT * cP)
        + k2 * (cF * cP * sF)
        + k3 * (cF * cT) * (sT * sP - sF * cT * cP),
        (4, 4): I4 + (I6 - I4) * sT ** 2,
        (5, 5): I5 + (I4 * sT ** 2 + I6 * cT ** 2) * tF ** 2,
        (6, 6): I6 + (I4 - I6) * sT ** 2 / cF ** 2,
        (4, 5): (I4 - I6) * sT * cT * tF,
        (4, 6): (I6 - I4) * sT * cT / cF,
        (5, 6): -(I4 * sT ** 2 + I6 * cT ** 2) * tF / cF,
    }
    return e


_A1 = _sym6(_buoy_entries(P["a11"], P["a22"], P["a33"], m_b, P["J_b_xx"] + P["a44"],
                          P["J_b_yy"] + P["a55"], P["J_b_zz"] + P["a66"]))
_A2 = _sym6(_buoy_entries(P["b11"], P["b22"], P["b33"], 0, P["b44"], P["b55"], P["b66"]))


def _uav_entries():
    Jx, Jy, Jz = P["J_u_xx"], P["J_u_yy"], P["J_u_zz"]
    sT, cT, cF, tF = sin(theta_u), cos(theta_u), cos(phi_u), tan(phi_u)
    return {
        (1, 1): m_u, (2, 2): m_u, (3, 3): m_u,
        (1, 2): 0, (1, 3): 0, (2, 3): 0,
        (4, 4): Jx + (Jz - Jx) * sT ** 2,
        (5, 5): Jy + (Jx * sT ** 2 + Jz * cT ** 2) * tF ** 2,
        (6, 6): Jz + (Jx - Jz) * sT ** 2 / cF ** 2,
        (4, 5): (Jx - Jz) * sT * cT * tF,
        (4, 6): (Jz - Jx) * sT * cT / cF,
        (5, 6): -(Jx * sT ** 2 + Jz * cT ** 2) * tF / cF,
    }


_B3 = _sym6(_uav_entries())

# placeholder -> printed explicit entry
MB_EXPLICIT = {Mb[(i, j)]: _A1[i - 1, j - 1] for i in range(1, 7) for j in range(i, 7)}
DB_EXPLICIT = {Db[(i, j)]: _A2[i - 1, j - 1] for i in range(1, 7) for j in range(i, 7)}
MU_EXPLICIT = {Mu[(i, j)]: _B3[i - 1, j - 1] for i in range(1, 7) for j in range(i, 7)}


# --------------------------------------------------------------------------
# Kinetic energy (D13), coupled matrices (40)-(44), equations (45)
# --------------------------------------------------------------------------
def _quad(M, idx, rates):
    """sum_i rate_i * (sum_j M[(idx_i, idx_j)] rate_j), the printed row layout."""
    return sum(ri * sum(M[(i, j)] * rj for j, rj in zip(idx, rates))
               for i, ri in zip(idx, rates))


_K_D13 = sp.Rational(1, 2) * (
    x_b_d * ((Mb[(1, 1)] + m_u) * x_b_d + Mb[(1, 2)] * y_b_d + Mb[(1, 3)] * z_b_d)
    + y_b_d * (Mb[(2, 1)] * x_b_d + (Mb[(2, 2)] + m_u) * y_b_d + Mb[(2, 3)] * z_b_d)
    + z_b_d * (Mb[(3, 1)] * x_b_d + Mb[(3, 2)] * y_b_d + (Mb[(3, 3)] + m_u) * z_b_d)
    + m_u * ((l * alpha_d) ** 2 + (l * ca * varphi_d) ** 2
             - 2 * (l * sa * cf * alpha_d * x_b_d) - 2 * (l * ca * sf * varphi_d * x_b_d)
             - 2 * (l * sa * sf * alpha_d * y_b_d) + 2 * (l * ca * cf * varphi_d * y_b_d)
             + 2 * (l * ca * alpha_d * z_b_d))
    + _quad(Mb, (4, 5, 6), (phi_b_d, theta_b_d, psi_b_d))
    + _quad(Mu, (4, 5, 6), (phi_u_d, theta_u_d, psi_u_d))
)

_M15 = sp.Matrix([
    [Mb[(1, 1)] + m_u, Mb[(1, 2)], Mb[(1, 3)], -m_u * l * sa * cf, -m_u * l * ca * sf],
    [Mb[(2, 1)], Mb[(2, 2)] + m_u, Mb[(2, 3)], -m_u * l * sa * sf, m_u * l * ca * cf],
    [Mb[(3, 1)], Mb[(3, 2)], Mb[(3, 3)] + m_u, m_u * l * ca, 0],
    [-m_u * l * sa * cf, -m_u * l * sa * sf, m_u * l * ca, m_u * l ** 2, 0],
    [-m_u * l * ca * sf, m_u * l * ca * cf, 0, 0, m_u * l ** 2 * ca ** 2],
])

_C15 = m_u * l * sp.Matrix([
    [0, 0, 0, -ca * cf * alpha_d + 2 * sa * sf * varphi_d, -ca * cf * varphi_d],
    [0, 0, 0, -ca * sf * alpha_d - 2 * sa * cf * varphi_d, -ca * sf * varphi_d],
    [0, 0, 0, -sa * alpha_d, 0],
    [0, 0, 0, 0, l * sa * ca * varphi_d],
    [0, 0, 0, -2 * l * sa * ca * varphi_d, 0],
])

_Dmat15 = sp.Matrix(5, 5, lambda i, j: Db[(i + 1, j + 1)] if i < 3 and j < 3 else 0)

_xt = (xt_b_d, yt_b_d, zt_b_d)
_qdd3 = (x_b_dd, y_b_dd, z_b_dd)


def _row3(M, i, v):
    return sum(M[(i, j)] * vj for j, vj in zip((1, 2, 3), v))


_45a = ((Mb[(1, 1)] + m_u) * x_b_dd + Mb[(1, 2)] * y_b_dd + Mb[(1, 3)] * z_b_dd
        + _row3(Db, 1, _xt)
        - m_u * l * (ca * cf * alpha_d ** 2 - 2 * sa * sf * alpha_d * varphi_d
                     + ca * cf * varphi_d ** 2 + sa * cf * alpha_dd + ca * sf * varphi_dd)
        - u_x)
_45b = (Mb[(2, 1)] * x_b_dd + (Mb[(2, 2)] + m_u) * y_b_dd + Mb[(2, 3)] * z_b_dd
        + _row3(Db, 2, _xt)
        - m_u * l * (ca * sf * alpha_d ** 2 + 2 * sa * cf * alpha_d * varphi_d
                     + ca * sf * varphi_d ** 2 + sa * sf * alpha_dd - ca * cf * varphi_dd)
        - u_y)
_45c = (Mb[(3, 1)] * x_b_dd + Mb[(3, 2)] * y_b_dd + (Mb[(3, 3)] + m_u) * z_b_dd
        + _row3(Db, 3, _xt)
        - m_u * l * (sa * alpha_d ** 2 - ca * alpha_dd)
        + (m_u + m_b - rho_w * Upsilon_im) * g
        - u_z)
_45d = (m_u * l * (-sa * cf * x_b_dd - sa * sf * y_b_dd + ca * z_b_dd
                   + l * sa * ca * varphi_d ** 2)
        + m_u * l ** 2 * alpha_dd + m_u * g * (l * ca)
        - l * u_al)
_45e = (m_u * l * (-ca * sf * x_b_dd + ca * cf * y_b_dd - l * sa * ca * alpha_d * varphi_d)
        + m_u * l ** 2 * ca ** 2 * varphi_dd + m_u * g * (l * ca)
        - l * u_vp)

# --------------------------------------------------------------------------
# Appendix D: (D14)-(D18)
# --------------------------------------------------------------------------
_D14 = sp.Matrix([
    (Mb[(1, 1)] + m_u) * x_b_dd + Mb[(1, 2)] * y_b_dd + Mb[(1, 3)] * z_b_dd
    + m_u * l * (-sa * cf * alpha_dd - ca * cf * alpha_d ** 2 - ca * sf * varphi_dd
                 - ca * cf * varphi_d ** 2 + 2 * sa * sf * alpha_d * varphi_d),
    Mb[(2, 1)] * x_b_dd + (Mb[(2, 2)] + m_u) * y_b_dd + Mb[(2, 3)] * z_b_dd
    + m_u * l * (-sa * sf * alpha_dd - ca * sf * alpha_d ** 2 + ca * cf * varphi_dd
                 - ca * sf * varphi_d ** 2 - 2 * sa * cf * alpha_d * varphi_d),
    Mb[(3, 1)] * x_b_dd + Mb[(3, 2)] * y_b_dd + (Mb[(3, 3)] + m_u) * z_b_dd
    + m_u * l * (ca * alpha_dd - sa * alpha_d ** 2),
    m_u * (l ** 2 * alpha_dd - l * sa * (cf * x_b_dd + sf * y_b_dd) + l * ca * z_b_dd
           + l * (-ca * cf * alpha_d * x_b_d + sa * sf * alpha_d * x_b_d
                  - ca * sf * alpha_d * y_b_d - sa * cf * alpha_d * y_b_d
                  - sa * alpha_d * z_b_d)),
    m_u * (l ** 2 * (ca ** 2 * varphi_dd - 2 * sa * ca * alpha_d * varphi_d)
           + l * ca * (-sf * x_b_dd + cf * y_b_dd)
           + l * (sa * sf * alpha_d * x_b_d - ca * cf * alpha_d * x_b_d
                  - sa * cf * alpha_d * y_b_d - ca * sf * alpha_d * y_b_d)),
])

_D15 = sp.Matrix([
    m_u * l * (-l * sa * ca * varphi_d ** 2 - ca * cf * alpha_d * x_b_d
               + sa * sf * alpha_d * x_b_d - ca * sf * alpha_d * y_b_d
               - sa * cf * alpha_d * y_b_d - sa * alpha_d * z_b_d),
    m_u * l * (sa * sf * alpha_d * x_b_d - ca * cf * alpha_d * x_b_d
               - sa * cf * alpha_d * y_b_d - ca * sf * alpha_d * y_b_d),
])

_D16 = sp.Matrix([
    u1 * _X,
    u1 * _Y,
    u1 * cos(phi_u) * cos(theta_u) + rho_w * g * Upsilon_im,
    u1 * l * (-sa * cf * _X - sa * sf * _Y + ca * _Z),
    u1 * l * (-sf * _X + cf * _Y),
])

_D18 = sp.Matrix([0, 0, (m_b + m_u) * g, m_u * g * l * ca, 0, 0, 0, 0, 0, 0, 0])

# --------------------------------------------------------------------------
# Section 3: (50), (51), (55), (56)
# --------------------------------------------------------------------------
_50 = sp.Matrix([
    m_u * (r_dd - r * alpha_d ** 2 - r * ca ** 2 * varphi_d ** 2)
    - (u_r - T - m_u * g * sa - m_u * (ca * cf * x_b_dd + ca * sf * y_b_dd + sa * z_b_dd)),
    m_u * (r ** 2 * alpha_dd + 2 * r * r_d * alpha_d + r ** 2 * sa * ca * varphi_d ** 2)
    - (u_al - m_u * g * r * ca - m_u * r * (-sa * cf * x_b_dd - sa * sf * y_b_dd + ca * z_b_dd)),
    m_u * (r ** 2 * ca * varphi_dd + 2 * r * ca * r_d * varphi_d
           - 2 * r ** 2 * sa * alpha_d * varphi_d)
    - (u_vp - m_u * r * (-sf * x_b_dd + cf * y_b_dd)),
])

_55 = sp.Matrix([
    m_u * (-r * alpha_d ** 2 - r * ca ** 2 * varphi_d ** 2)
    - (-m_u * g * sa + u_r - T - m_u * (ca * cf * x_b_dd + ca * sf * y_b_dd + sa * z_b_dd)),
    m_u * (r ** 2 * alpha_dd + r ** 2 * sa * ca * varphi_d ** 2)
    - (-m_u * g * r * ca + r * u_al
       - m_u * r * (-sa * cf * x_b_dd - sa * sf * y_b_dd + ca * z_b_dd)),
    m_u * (r ** 2 * ca * varphi_dd - 2 * r ** 2 * sa * alpha_d * varphi_d)
    - (r * u_vp - m_u * r * (-sf * x_b_dd + cf * y_b_dd)),
])

_cpb, _spb = cos(psi_b), sin(psi_b)
_M_cp = m_u * sp.Matrix([
    [ca * (cf * _cpb + sf * _spb), 0, 0],
    [-r * sa * (cf * _cpb + sf * _spb), r ** 2, 0],
    [-r * (sf * _cpb - cf * _spb), 0, r ** 2 * ca],
])
_H_cp = sp.Matrix([
    m_u * (r * alpha_d ** 2 + r * ca ** 2 * varphi_d ** 2 - sa * z_b_dd - g * sa
           + ca * (cf * _spb - sf * _cpb) * dv_b),
    m_u * r * (-r * sa * ca * varphi_d ** 2 - ca * z_b_dd - g * ca
               - sa * (cf * _spb - sf * _cpb) * dv_b),
    m_u * r * (2 * r * alpha_d * varphi_d * sa - (sf * _spb + cf * _cpb) * dv_b),
])

# --------------------------------------------------------------------------
# UAV rotational model (27), (28)
# --------------------------------------------------------------------------
_Ju = sp.diag(P["J_u_xx"], P["J_u_yy"], P["J_u_zz"])
_Xi_u_d = sp.Matrix([phi_u_d, theta_u_d, psi_u_d])
_Om_u = R2u * _Xi_u_d
_C2u = (_Om_u.cross(_Ju * _Om_u)
        + _Ju * (R2u.diff(phi_u) * phi_u_d + R2u.diff(theta_u) * theta_u_d) * _Xi_u_d)
_r_GH_u = sp.Matrix([P["x_GH_u"], P["y_GH_u"], P["z_GH_u"]])
_tau_2u = sp.Matrix([u2, u3, u4]) + _r_GH_u.cross(R1u.T * RS * sp.Matrix([-T, 0, 0]))

# --------------------------------------------------------------------------
# Buoy: (17) with (18) (inertial and Coriolis part, in B_b), (22) tau_2,b, (D16) tau_6-11
# --------------------------------------------------------------------------
_M1pb = sp.diag(m_b + P["a11"], m_b + P["a22"], m_b + P["a33"])
_M2pb = sp.diag(P["J_b_xx"] + P["a44"], P["J_b_yy"] + P["a55"], P["J_b_zz"] + P["a66"])
_C12b = sp.Matrix([
    [0, (m_b + P["a33"]) * w_b, -(m_b + P["a22"]) * v_b],
    [-(m_b + P["a33"]) * w_b, 0, (m_b + P["a11"]) * u_b],
    [(m_b + P["a22"]) * v_b, -(m_b + P["a11"]) * u_b, 0],
])
_C2b = sp.Matrix([
    [0, P["J_b_zz"] * rr_b, -P["J_b_yy"] * q_b],
    [-P["J_b_zz"] * rr_b, 0, P["J_b_xx"] * p_b],
    [P["J_b_yy"] * q_b, -P["J_b_xx"] * p_b, 0],
])
_Mpb = sp.diag(_M1pb, _M2pb)
_Cpb = sp.Matrix(sp.BlockMatrix([[sp.zeros(3, 3), _C12b], [_C12b, _C2b]]))
_17 = _Mpb * sp.Matrix(DNU_B) + _Cpb * sp.Matrix(NU_B)
R1b = R1(phi_b, theta_b, psi_b)
_r_GH_b = sp.Matrix([P["x_GH_b"], P["y_GH_b"], P["z_GH_b"]])
_r_GB = sp.Matrix([P["x_GB"], P["y_GB"], P["z_GB"]])
_F_B = sp.Matrix([0, 0, rho_w * g * Upsilon_im])
_tau_2b = _r_GB.cross(_F_B) + (R1b * _r_GH_b).cross(RS * sp.Matrix([T, 0, 0]))

# --------------------------------------------------------------------------
# Water model (11)-(16) for one component, n = 1
# --------------------------------------------------------------------------
_A, _w, _psw, _sig = A_w[0], omega_w[0], psi_w[0], sigma_w[0]
_k = _w ** 2 / g
_arg = -_k * xw * cos(_psw) - _k * yw * sin(_psw) + _w * t + _sig
_arg13 = _w * t - _k * xw * cos(_psw) - _k * yw * sin(_psw) + _sig

# --------------------------------------------------------------------------
# (62)
# --------------------------------------------------------------------------
_u1c = sp.sqrt(u_xc ** 2 + u_yc ** 2 + u_zc ** 2)

# --------------------------------------------------------------------------
# Kinematics (4), (6), (8); current (14); damping (19)-(20); buoy in W (21); UAV drag (29);
# surface velocity (33); Euler-Lagrange (35)-(39); references (47)-(48); (49); control (57)-(65)
# --------------------------------------------------------------------------
RREL = tuple(_real(f"{c}_rel") for c in "xyz")          # r_rel = r_u - r_b of (4), (8)
RUDD = tuple(_real(f"{c}dd_u") for c in "xyz")          # r_u_ddot of (49)
_x, _y, _z = RREL
_4 = sp.Matrix([sp.sqrt(_x ** 2 + _y ** 2 + _z ** 2), sp.atan(_z / sp.sqrt(_x ** 2 + _y ** 2)), sp.atan2(_y, _x)])

# (19)-(20): D'_b = D_S + D_P with the skin friction D_S,i = C_S,i A_wt rho_w/2 |nu~_1,b,i| (i = 1-3);
# C_S,i, A_wt, nu~ and D_S,4-6 (not given: "approximated by the moments of D_S,1-3") are placeholders
C_S = tuple(_real(f"C_S{i}") for i in (1, 2, 3))
A_wt = _real("A_wt")
NUT = tuple(_real(f"nut_b{i}") for i in (1, 2, 3))
D_S_ROT = tuple(_real(f"D_S{i}") for i in (4, 5, 6))
_D_S = [C_S[i] * A_wt * rho_w / 2 * sp.Abs(NUT[i]) for i in range(3)] + list(D_S_ROT)
_b = [P[f"b{i}{i}"] for i in range(1, 7)]
_19_20 = sp.diag(*[_b[i] + _D_S[i] for i in range(6)])   # D_P's second block read as b_2,b (NOTATION)

# (21): M_b eta_ddot + C_b eta_dot + D_b eta~ + G_b - tau_b, tau_b of (22); C_b eta_dot a placeholder
CB_ETA = tuple(_real(f"Cb_eta{i}") for i in range(1, 7))
_eta_dd = (x_b_dd, y_b_dd, z_b_dd, phi_b_dd, theta_b_dd, psi_b_dd)
_eta_t = (xt_b_d, yt_b_d, zt_b_d, phi_b_d, theta_b_d, psi_b_d)

# (29): D_u,i = C_u,i A_cs,i rho_a/2 |v~_u,i|, v~_u = R_1,u^T (r_u_dot - U_wd) with (C12) for r_u_dot, U_wd of symbols

# (59): backstepping on one row; k_1 (0 for u_b), k_2, gamma; Z = -Phi' Theta^ - H'
E1, EI, ED, XDD, ZH, K1, K2, GAM = (tuple(_real(f"{n}{i}") for i in (1, 2, 3))
                                     for n in ("e", "eI", "ed", "Xdd", "Z", "k1_", "k2_", "gam"))

# (60), (61): the thrust command; phi_c, theta_c the commanded tilt
phi_c, theta_c, u1c = _real("phi_c"), _real("theta_c"), _real("u1c")
u_rc, u_alc, u_vpc = _real("u_rc"), _real("u_alc"), _real("u_vpc")


def euler_lagrange_35(L: sp.Expr, q, qd, qdd, Dq: sp.Matrix, tau: sp.Matrix) -> sp.Matrix:
    """(35) as residual: d/dt dL/dq_dot - dL/dq + dP/dq_dot - tau, dP/dq_dot := D q~ of (36)."""
    p = sp.Matrix([L.diff(v) for v in qd])
    ddt = p.jacobian(list(q)) * sp.Matrix(qd) + p.jacobian(list(qd)) * sp.Matrix(qdd)
    return ddt - sp.Matrix([L.diff(c) for c in q]) + Dq - tau


def gains_section_4_1() -> dict[str, tuple]:
    """Section 4.1's gains as printed: k_P, k_I, k_D of (53), k'_P, k'_I, k'_D of (58), k'' of (65)."""
    return {"kP": (45, 9.6, 9.6), "kI": (9, 5.6, 5.6), "kD": (19.5, 1.6, 1.6),
            "kP_v": (25, 9.6, 9.6), "kI_v": (12, 5.6, 5.6), "kD_v": (0, 1.6, 1.6),
            "kP_att": (10, 10, 30), "kI_att": (0.2, 0.2, 0.6), "kD_att": (5, 5, 15)}


# The authors' code (AUBVRL/3D-Tethered-UAV-buoy src/init_ML_UAV_3D_2.m, and the alpha loop of their
# 2-D predecessor AUBVRL/Marine-Locomotive-UAV): alpha and varphi k_I 1.6, k_D 5.6 in both outer laws
GAINS_CORRECTION = {"kI": (0, -4, -4), "kD": (0, 4, 4), "kI_v": (0, -4, -4), "kD_v": (0, 4, 4)}
GAINS_AUTHORS_CODE = {"kI": (9, 1.6, 1.6), "kD": (19.5, 5.6, 5.6), "kI_v": (12, 1.6, 1.6), "kD_v": (0, 5.6, 5.6)}


# --------------------------------------------------------------------------
# The table
# --------------------------------------------------------------------------
_ENTRIES = [
    ("(1)", R1(phi_u, theta_u, psi_u), "R_{1,u}; function R1 gives any angles."),
    ("(2)", R2u, "R_{2,u}; function R2 gives any angles."),
    ("(3)", Rz(psi_u), "R_{z,u}; function Rz gives any angle."),
    ("(C4)", R_alpha(alpha), "Printed R_alpha (det -1: W' is left-handed, Fig. 2)."),
    ("(C5)", R_varphi(varphi), ""),
    ("(5)", RS, "The printed expanded matrix, not computed from (C4),(C5). The text "
     "after (5) says R_varphi, R_alpha are 'defined in C4 and C5' (order swapped)."),
    ("(7)", sp.Matrix([r * ca * cf, r * ca * sf, r * sa]), ""),
    ("(9)", sp.Matrix([x_b, y_b, z_b]) + RS * sp.Matrix([r, 0, 0]), "r_u = r_b + R_S2C r, r = [r, 0, 0] in W'."),
    ("(C9)", sp.Matrix([x_b, y_b, z_b]) + RS * sp.Matrix([l, 0, 0]), "r_u = r_b + R_S2C [l, 0, 0]."),
    ("(C7a)", sp.Matrix([r, 0, 0]), "r = r e_r, on (e_r, e_alpha, e_varphi)."),
    ("(10a)", sp.Matrix([x_b_d, y_b_d, z_b_d]) + RS * sp.Matrix(RD_W), "r_u_dot = r_b_dot + R_S2C r_dot; "
     "r_dot on (e_r, e_alpha, e_varphi) is the placeholder RD_W (its entries are (C7b))."),
    ("(C11)", sp.Matrix([x_b_d, y_b_d, z_b_d]) + RS * sp.Matrix(RD_W), "as (10a)."),
    ("(10b)", sp.Matrix([x_b_dd, y_b_dd, z_b_dd]) + RS * sp.Matrix(RDD_W), "r_u_ddot = r_b_ddot + R_S2C r_ddot; "
     "r_ddot on (e_r, e_alpha, e_varphi) is the placeholder RDD_W (its entries are (C7c))."),
    ("(24)", R1u * sp.Matrix([0, 0, u1]), "f_u,C = R_1,u f_u, f_u = [0, 0, u_1]."),
    ("(26)", RS.T * sp.Matrix([u_x, u_y, u_z]), "f_u,S = R_C2S f_u,C with R_C2S = R_S2C^T and (25)."),
    ("(D17)", sp.zeros(11, 1), "d/dt dU/d eta_dot = 0."),
    ("(C6)", sp.Matrix([
        [0, alpha_d, ca * varphi_d],
        [-alpha_d, 0, -sa * varphi_d],
        [-ca * varphi_d, sa * alpha_d, 0],
    ]), "Row i: coefficients of d/dt e_i (i = r, alpha, varphi) on (e_r, e_alpha, "
        "e_varphi). Row 3 is printed with s_alpha*alpha_dot on e_alpha."),
    ("(C7b)", sp.Matrix([r_d, r * alpha_d, r * ca * varphi_d]), "On (e_r, e_alpha, e_varphi)."),
    ("(C7c)", sp.Matrix([
        r_dd - r * alpha_d ** 2 - r * ca ** 2 * varphi_d ** 2,
        r * alpha_dd + 2 * r_d * alpha_d + r * sa * ca * varphi_d ** 2,
        r * varphi_d * ca + 2 * r_d * varphi_d * ca - 2 * r * alpha_d * varphi_d * sa,
    ]), "On (e_r, e_alpha, e_varphi). Our copy prints the first e_varphi term as "
        "r*\\dot{varphi}*c_alpha (single dot), transcribed so; varphi_dd therefore does "
        "not appear. A double dot may have been lost in the text copy."),
    ("(C8)", sp.Matrix([u_r, u_al, u_vp]), "[u_r, u_alpha, u_varphi] in u1 and UAV angles."),
    ("(C10)", sp.Matrix([x_b + l * ca * cf, y_b + l * ca * sf, z_b + l * sa]), ""),
    ("(C12)", sp.Matrix([
        x_b_d + (-l * sa * cf) * alpha_d + (-l * ca * sf) * varphi_d,
        y_b_d + (-l * sa * sf) * alpha_d + (l * ca * cf) * varphi_d,
        z_b_d + (l * ca) * alpha_d,
    ]), ""),
    ("(25)", sp.Matrix([u_x, u_y, u_z]), "[u_x, u_y, u_z]."),
    ("(A1)", _A1, "M_b from the printed entries with buoy angles; symmetric fill; "
     "entries the paper does not list (rows 1-3 x cols 4-6) are zero. M_b,23 is "
     "printed with +a11(c_phi s_theta)(...). M_b,46 is garbled in our copy "
     "('[(J_zz+a66) - (J_xx+a44) s_theta c_phi / c_phi', bracket unclosed); read by "
     "analogy with (B3) M_u,46 and (A2) D_b,46 as [(J_zz+a66)-(J_xx+a44)] "
     "s_theta c_theta / c_phi."),
    ("(A2)", _A2, "D_b from the printed entries; symmetric fill, unlisted entries zero. "
     "D_b,23 is printed with +b11(c_phi s_theta)(...)."),
    ("(B3)", _B3, "M_u; symmetric fill; unlisted entries (rows 1-3 x cols 4-6) zero."),
    ("(D13)", _K_D13, "Second (expanded) form of K in (D13) (= (37)); Mb/Mu placeholders "
     "with M_b,ji = M_b,ij."),
    ("(38)", m_b * g * z_b + m_u * g * (z_b + l * sa), "U."),
    ("(40)", _M15, "M_{1-5}; Mb placeholders."),
    ("(41)", _C15, "C_{1-5}."),
    ("(42)", _Dmat15, "D_{1-5}; Db placeholders."),
    ("(43)", sp.Matrix([0, 0, (m_b + m_u) * g, m_u * g * l * ca, 0]), "G_{1-5}."),
    ("(44)", sp.Matrix([u_x, u_y, u_z, l * u_al, l * u_vp]),
     "tau_{1-5} with (25) and (C8) substituted; no buoyancy term (unlike (D16))."),
    ("(45a)", _45a, "Residual LHS-RHS. The printed \\dot{\\tilde x}_b is taken as the "
     "relative velocity x~_b of (21) (symbol xt_b_d), likewise y, z."),
    ("(45b)", _45b, "Residual; relative velocities as in (45a)."),
    ("(45c)", _45c, "Residual; our copy prints the immersed volume as \\gamma_{im}, "
     "read as Upsilon_im."),
    ("(45d)", _45d, "Residual."),
    ("(45e)", _45e, "Residual, as printed: Coriolis term -l s_alpha c_alpha "
     "alpha_dot varphi_dot (factor 1) and gravity term m_u g (l c_alpha)."),
    ("(50)", _50, "Residuals of the three equations; the RHS continues on the next "
     "printed line. u_alpha, u_varphi appear without a factor r, as printed."),
    ("(55)", _55, "Residuals; the paper keeps r although r = l here."),
    ("(51) M_dc", m_u * sp.diag(1, r ** 2, r ** 2 * ca), "M_dc."),
    ("(51) b_dc", sp.diag(1, r, r), "b_dc."),
    ("(51) Phi_dc", sp.Matrix([-1, 0, 0]), "Phi_dc (regressor of Theta_dc = T)."),
    ("(51) H_dc1", m_u * (r * alpha_d ** 2 + r * ca ** 2 * varphi_d ** 2 - ca * cf * x_b_dd
                          - ca * sf * y_b_dd - sa * z_b_dd - g * sa),
     "H_dc,1 only. H_dc,2 is cut off mid-expression in our copy and H_dc,3 is missing "
     "(the text jumps into the proof of Theorem 1), so both are omitted."),
    ("(56) M_cp", _M_cp, "Multiplies [du_b, alpha_dd, varphi_dd] (the paper writes "
     "Xddot'_1 with X'_1 = [u_b, alpha, varphi])."),
    ("(56) H_cp", _H_cp, "Uses the sway acceleration dv_b and z_b_dd."),
    ("(56) b_cp", sp.diag(1, r, r), "b_cp."),
    ("(D14)", _D14, "d/dt(dK/dq_dot_i), i = x_b, y_b, z_b, alpha, varphi, as printed "
     "(rows 4-5 carry alpha_dot in products where s_varphi/c_varphi were differentiated)."),
    ("(D15)", _D15, "[dK/dalpha, dK/dvarphi] as printed (same alpha_dot pattern as (D14))."),
    ("(D16)", _D16, "tau_1..tau_5; tau_3 includes rho_w g Upsilon_im."),
    ("(D18)", _D18, "dU/dq, 11 entries."),
    ("(22)", sp.Matrix([T * ca * cf, T * ca * sf, T * sa + rho_w * g * Upsilon_im]),
     "tau_{1,b}. Printed with c_\\phi, s_\\phi (no subscript); read as the tether "
     "azimuth varphi, since the line equals R_S2C T'_b + F_B."),
    ("(27) M_2u", _Ju * R2u, "M_{2,u} = J_u R_{2,u}."),
    ("(27) C_2u", _C2u, "C_{2,u} eta_dot_{2,u} = Omega_u x (J_u Omega_u) + J_u(dR2/dphi "
     "phi_dot + dR2/dtheta theta_dot) Xi_dot_u, Omega_u = R_{2,u} Xi_dot_u (the paper "
     "writes eta_dot_u on the left)."),
    ("(28)", _tau_2u, "tau_{2,u} = [u2,u3,u4] + r_GH,u x (R_{1,u}^T R_S2C [-T,0,0]), "
     "with the printed (1) and (5)."),
    ("(46)", sp.asin((zbar_u - z_b) / rbar), "alpha_bar."),
    ("(17)-(18)", _17, "M'_b nu_dot_b + C'_b nu_b of (17) in B_b, with C'_b = [O, C'_12; C'_21, C'_2] of (18) "
     "(C'_21 = C'_12 as printed) and M'_b = diag(m_b I + a_1, J_b + a_2); nu_b = [u_b, v_b, w_b, "
     "p_b, q_b, r_b], the yaw rate r_b named rr_b. The damping, gravity and force terms of (17) are "
     "(19)-(22)."),
    ("(22) tau_2b", _tau_2b, "tau_{2,b} = r_GB x F_B + (R_{1,b} r_GH,b) x (R_S2C T'_b), a moment in W."),
    ("(D16) tau_6-11", sp.Matrix.vstack(_tau_2u, _tau_2b), "tau_{6-8} = tau_{2,u} (28), tau_{9-11} = "
     "tau_{2,b} (22), as the text after (D16) states."),
    ("(62)", sp.Matrix([
        _u1c,
        sp.atan(u_xc * sin(psi_c) - u_yc * cos(psi_c)) / u_zc,
        sp.asin(u_xc * cos(psi_c) + u_yc * sin(psi_c)) / _u1c,
    ]), "[u_1c, phi_c, theta_c] as printed: the division by u_zc (resp. u_1c) is "
        "outside atan (resp. arcsin). u_1c in theta_c is replaced by the first row. "
        "psi_c stands for psi_{u,c}. See '(62) intended'."),
    ("(62) intended", sp.Matrix([
        _u1c,
        sp.atan((u_xc * sin(psi_c) - u_yc * cos(psi_c)) / u_zc),
        sp.asin((u_xc * cos(psi_c) + u_yc * sin(psi_c)) / _u1c),
    ]), "Evident intended reading of (62): the quotients are the arguments of "
        "atan/arcsin. Not printed so."),
    ("(66)", sp.Matrix([
        ((m_b + P["a11"]) * du_b + Dp_b_11 * u_b)
        / (cos(psi_b) * ca * cf + sin(psi_b) * ca * sf),
        (m_u * dw_u + m_u * g * (cos(phi_u) * cos(theta_u)) - u1)
        / (cos(psi_u) * ca * cf + sin(psi_u) * ca * sf),
    ]), "[case |alpha - pi/2| > eps_alpha, case |alpha - pi/2| <= eps_alpha]."),
    ("(11)", _A * sin(_arg), "zeta for one component (n = 1) at (xw, yw), k = omega^2/g."),
    ("(12)", sp.Matrix([
        _w * _A * sp.exp(_k * zw) * sin(_arg) * cos(_psw),
        _w * _A * sp.exp(_k * zw) * sin(_arg) * sin(_psw),
        _w * _A * sp.exp(_k * zw) * cos(_arg),
    ]), "[u_w, v_w, w_w], one component."),
    ("(13)", sp.Matrix([
        sp.atan(-_A * _k * sin(_psw) * cos(_arg13)),
        sp.atan(-_A * _k * cos(_psw) * cos(_arg13)),
    ]), "[phi_w, theta_w], one component (the sum sits inside atan in the paper)."),
    ("(15)", sp.Matrix([
        cos(_psw) * _A ** 2 * _w * _k * sp.exp(2 * _k * zw),
        sin(_psw) * _A ** 2 * _w * _k * sp.exp(2 * _k * zw),
    ]), "[u_s, v_s], one component."),
    ("(16)", sp.Matrix([U_1 * cos(psi_1), U_1 * sin(psi_1)]), "[u_1, v_1]."),
    ("(31)", m_b * g / sa, "Upper bound on T."),
    ("(34)", _w - _w ** 2 * V / g * cos(_psw - psi_V), "omega_e for one component (n = 1)."),
]

_E = {k: e for k, e, _ in _ENTRIES}
_Mb6 = sp.Matrix(6, 6, lambda i, j: Mb[(i + 1, j + 1)])
_Db6 = sp.Matrix(6, 6, lambda i, j: Db[(i + 1, j + 1)])
_at_buoy = {xw: x_b, yw: y_b, zw: z_b}
_UC = _E["(15)"].col_join(sp.zeros(1, 1)) + _E["(16)"].col_join(sp.zeros(1, 1))        # (14) = (15) + (16)
_v_u = R1u.T * (_E["(C12)"] - sp.Matrix([u_wd, v_wd, 0]))
_eta_u_d = _E["(C12)"].col_join(sp.Matrix([phi_u_d, theta_u_d, psi_u_d]))
_eta_b_d = sp.Matrix([x_b_d, y_b_d, z_b_d, phi_b_d, theta_b_d, psi_b_d])
_Mu6 = sp.Matrix(6, 6, lambda i, j: Mu[(i + 1, j + 1)])
_psi_V = sp.atan(v_b / u_b)
# (57): b', Phi', H' = M_cp^-1 [b_cp, Phi_cp, H_cp] with the printed (56)
_Mcp_inv = _inverse(_M_cp)
_57 = sp.Matrix.hstack(_Mcp_inv * sp.diag(1, r, r), _Mcp_inv * sp.Matrix([-1, 0, 0]), _Mcp_inv * _H_cp)
KP_V, KI_V, KD_V, KP_A, KI_A, KD_A = (tuple(_real(f"{n}{i}") for i in (1, 2, 3))
                                      for n in ("kPv", "kIv", "kDv", "kPa", "kIa", "kDa"))
T_hat = _real("T_hat")
_nu = [-KP_V[i] * E1[i] - KI_V[i] * EI[i] - KD_V[i] * ED[i] + XDD[i] for i in range(3)]
_58 = _inverse(_57[:, :3]) * (sp.Matrix(_nu) - _57[:, 3] * T_hat - _57[:, 4])
# (59): e'_2 = X'_1_dot - Upsilon', Upsilon' = X~'_1_dot - k'_1 e'_1 (the u_b row: e'_2,1 = u_b - u_b_bar),
# delta^' = gamma' int e'_2 (zero at the start); the bracket of U' = b'^-1 [...]
_e2 = [E1[0]] + [ED[i] + K1[i] * E1[i] for i in (1, 2)]
_int_e2 = [EI[0]] + [E1[i] + K1[i] * EI[i] for i in (1, 2)]
_Ups_d = [XDD[0]] + [XDD[i] - K1[i] * ED[i] for i in (1, 2)]
_e_star = [0, E1[1], E1[2]]
_59 = sp.Matrix([ZH[i] - GAM[i] * _int_e2[i] + _Ups_d[i] - _e_star[i] - K2[i] * _e2[i] for i in range(3)])
# (63)-(65): M_ur = M_2,u (27), Phi_ur, H_ur = -C_2,u eta_dot - D_2,u eta~ with D_2,u = D'_2,u R_2,u
_M_ur = _Ju * R2u
_Phi_ur = _r_GH_u.cross(R1u.T * RS * sp.Matrix([-1, 0, 0]))
_H_ur = -_C2u - sp.diag(P["D_u4"], P["D_u5"], P["D_u6"]) * R2u * _Xi_u_d
_b_pp = _inverse(_M_ur)
_nu_a = sp.Matrix([-KP_A[i] * E1[i] - KI_A[i] * EI[i] - KD_A[i] * ED[i] + XDD[i] for i in range(3)])
_65 = _inverse(_b_pp) * (_nu_a - _b_pp * _Phi_ur * T_hat - _b_pp * _H_ur)
varphi_bar = _real("varphi_bar")

_ENTRIES += [
    ("(4)", _4, "[r, alpha, varphi] from r_rel = [x_rel, y_rel, z_rel] (placeholders RREL)."),
    ("(6)", RS * sp.Matrix([r, 0, 0]), "r_rel = R_S2C r, r = [r, 0, 0]."),
    ("(8)", RS.T * sp.Matrix(RREL), "r = R_C2S r_rel with R_C2S = R_S2C^T; r_rel the placeholders RREL."),
    ("(14)", _UC, "U_c = U_s + U_1 with the printed (15), (16), one wave component."),
    ("(19)-(20)", _19_20, "D'_b = D_S + D_P (D_W dropped, as the text says) in B_b; D_S,1-3 of (20) with "
     "placeholders C_S,i, A_wt, nu~_1,b (NUT); D_S,4-6 placeholders (the paper gives no formula). D_P's "
     "rotational block printed b_1,b, read as b_2,b (notation slip)."),
    ("(21)", _Mb6 * sp.Matrix(_eta_dd) + sp.Matrix(CB_ETA) + _Db6 * sp.Matrix(_eta_t)
     + sp.Matrix([0, 0, m_b * g, 0, 0, 0]) - _E["(22)"].col_join(_tau_2b),
     "Residual; C_b eta_dot the placeholder CB_ETA (its definition is (23)); tau_b = [tau_1,b; tau_2,b] "
     "of (22); eta~ = [x~_b, y~_b, z~_b, Xi_b_dot]."),
    ("(29)", sp.diag(*[P[f"C_u{i}"] * P[f"A_u{i}"] * P["rho_a"] / 2 * sp.Abs(_v_u[i - 1]) for i in (1, 2, 3)]),
     "D'_1,u, v~_u = R_1,u^T (r_u_dot - U_wd) with r_u_dot of (C12), U_wd = [u_wd, v_wd, 0]."),
    ("(33)", sp.Matrix([sp.sqrt(u_b ** 2 + v_b ** 2), _psi_V]), "[V, psi_V]."),
    ("(36)", sp.Matrix([x_b_d, y_b_d, z_b_d, alpha_d, varphi_d, phi_u_d, theta_u_d, psi_u_d, phi_b_d,
                        theta_b_d, psi_b_d]) - (_E["(12)"].xreplace(_at_buoy) + _UC.xreplace(_at_buoy)).col_join(
        sp.zeros(8, 1)), "q~_dot with U_w of (12) and U_c of (14) at the buoy, one wave component."),
    ("(37)", sp.Rational(1, 2) * ((_eta_u_d.T * _Mu6 * _eta_u_d)[0] + (_eta_b_d.T * _Mb6 * _eta_b_d)[0]),
     "1/2 eta_u_dot^T M_u eta_u_dot + 1/2 eta_b_dot^T M_b eta_b_dot, r_u_dot of (C12); Mu, Mb placeholders."),
    ("(47)", sp.Matrix([varphi_bar]), "psi_u_bar = varphi_bar."),
    ("(48)", sp.Matrix([sp.cos(_psi_V - varphi), sp.sin(_psi_V - varphi)]),
     "epsilon_psi = psi_V - varphi_bar with psi_V of (33), at the steady state varphi = varphi_bar; on the unit "
     "circle."),
    ("(49)", RS.T * (m_u * sp.Matrix(RUDD)) - m_u * (RS.T * sp.Matrix([x_b_dd, y_b_dd, z_b_dd])),
     "m_u r_ddot on (e_r, e_alpha, e_varphi); r_u_ddot the placeholders RUDD."),
    ("(57)", _57, "[b', Phi', H'] = M_cp^-1 [b_cp, Phi_cp, H_cp] with the printed (56)."),
    ("(58)", _58, "U' = b'^-1 [nu - Phi' Theta^' - H'], nu = X_bar_ddot - k'_P e - k'_I e^I - k'_D e_dot; "
     "the errors, gains and T_hat are symbols (E1, EI, ED, XDD, KP_V, ...)."),
    ("(59)", _59, "The bracket of U' = b'^-1 [...], Z = -Phi' Theta^' - H'; rows u_b, alpha, varphi with "
     "k'_1 = [0, k'_1,alpha, k'_1,varphi]."),
    ("(60)", sp.Matrix([ca * cf * u_rc - sa * cf * u_alc - sf * u_vpc, ca * sf * u_rc - sa * sf * u_alc + cf * u_vpc,
                        sa * u_rc + ca * u_alc]), "[u_x,c, u_y,c, u_z,c]."),
    ("(61)", u1c * sp.Matrix([sin(theta_c) * cos(psi_c) + sin(phi_c) * cos(theta_c) * sin(psi_c),
                              sin(theta_c) * sin(psi_c) - sin(phi_c) * cos(theta_c) * cos(psi_c),
                              cos(phi_c) * cos(theta_c)]), "U_C,c = R_1,u [0, 0, u_1,c] at the commanded angles."),
    ("(63)", sp.Matrix.hstack(_M_ur, _Phi_ur, _H_ur), "[M_ur, Phi_ur, H_ur] with M_2,u, C_2,u, D_2,u of (27)."),
    ("(64)", _b_pp, "b'' = M_ur^-1 b_ur, b_ur = I."),
    ("(65)", _65, "U'' = b''^-1 [nu'' - Phi'' Theta^'' - H''] with (63), (64); symbols as (58)."),
    ("(67)", _E["(13)"].xreplace({xw: x_b, yw: y_b}), "[phi_b, theta_b] = [phi_w, theta_w] of (13) at the buoy."),
]

EXTRA_SYMBOLS += (*RREL, *RUDD, *C_S, A_wt, *NUT, *D_S_ROT, *CB_ETA, *E1, *EI, *ED, *XDD, *ZH, *K1, *K2, *GAM,
                  phi_c, theta_c, u1c, u_rc, u_alc, u_vpc, *KP_V, *KI_V, *KD_V, *KP_A, *KI_A, *KD_A, T_hat, varphi_bar)

PRINTED: dict[str, Printed] = {}
for _key, _expr, _note in _ENTRIES:
    PRINTED[_key] = Printed(_key.split(" ")[0], _expr, _note)
del _key, _expr, _note


def get(key: str) -> Printed:
    """The printed entry for ``key``, e.g. ``get("(45e)")``."""
    try:
        return PRINTED[key]
    except KeyError:
        raise KeyError(f"no printed equation {key!r}; known keys: "
                       f"{', '.join(PRINTED)}") from None


# --------------------------------------------------------------------------
# Errata: each printed term that differs from the derivation carries its correction,
# an expression in this module's notation (printed + correction = derived term, proved by
# ``derivation.verify``). Kinds: "modelling" (the mechanics is wrong), "typesetting" (a
# symbol, sign, dot or bracket slipped in an otherwise right term). Notation slips that do
# not change a value (a symbol used for two things, a term printed twice) are in NOTATION.
# --------------------------------------------------------------------------
@dataclass(frozen=True)
class Part:
    kind: str             # "modelling" | "typesetting"
    what: str             # what is wrong, one phrase
    delta: sp.Expr | sp.Matrix | object   # the correction (callable for (23): of M_b)


@dataclass(frozen=True)
class Erratum:
    key: str
    parts: tuple[Part, ...]
    effect: str           # effect on the simulation

    @property
    def kinds(self) -> str:
        return " + ".join(dict.fromkeys(p.kind for p in self.parts))

    def delta(self, *args):
        """The sum of the parts' corrections (callables are called with ``args``)."""
        total = None
        for p in self.parts:
            d = p.delta(*args) if callable(p.delta) else p.delta
            d = d if isinstance(d, sp.MatrixBase) else sp.Matrix([d])
            total = d if total is None else total + d
        return total


def _at(shape, entries: dict) -> sp.Matrix:
    """A matrix of ``shape`` with the given {(row, col): expr} entries (0-based), else 0."""
    M = sp.zeros(*shape)
    for (i, j), e in entries.items():
        M[i, j] = e
    return M


def _sym_at(n, entries: dict) -> sp.Matrix:
    M = sp.zeros(n, n)
    for (i, j), e in entries.items():
        M[i, j] = M[j, i] = e
    return M


def _euler_block(I4, I5, I6, phi, theta) -> sp.Matrix:
    """R_2^T diag(I) R_2 with the printed (2): the Euler-rate inertia of 1/2 w^T I w."""
    R = R2(phi, theta)
    return R.T * sp.diag(I4, I5, I6) * R


def _rot_block_fix(M_printed: sp.Matrix, I4, I5, I6, phi, theta) -> sp.Matrix:
    out = sp.zeros(6, 6)
    out[3:, 3:] = _euler_block(I4, I5, I6, phi, theta) - M_printed[3:, 3:]
    return out


def _buoy_23_fix(k1) -> sp.Matrix:
    """M_b,23 (D_b,23): -k1 (c_phi s_theta)(...) as in M_b,13, printed +k1."""
    cF, sF, cT, sT, cP, sP = (cos(phi_b), sin(phi_b), cos(theta_b), sin(theta_b), cos(psi_b), sin(psi_b))
    return _sym_at(6, {(1, 2): -2 * k1 * (cF * sT) * (cT * sP + sF * sT * cP)})


def M_b_translation(phi, theta, psi) -> sp.Matrix:
    """R_1 M'_1,b R_1^T with the printed (1): the W-frame translational inertia of (23)."""
    R = R1(phi, theta, psi)
    return R * sp.diag(m_b + P["a11"], m_b + P["a22"], m_b + P["a33"]) * R.T


def coriolis_23_correction(M: sp.Matrix, eta, eta_d) -> sp.Matrix:
    """(23): C_b eta_dot must be M_dot eta_dot - 1/2 d(eta_dot^T M eta_dot)/d eta (Euler-Lagrange
    of 1/2 eta_dot^T M eta_dot); the printed 1/2 M_dot eta_dot lacks 1/2 M_dot eta_dot - that gradient."""
    ed = sp.Matrix(eta_d)
    M_dot = sum((M.diff(e) * v for e, v in zip(eta, eta_d)), sp.zeros(*M.shape))
    grad = sp.Matrix([(ed.T * M.diff(e) * ed)[0] for e in eta])
    return sp.Rational(1, 2) * M_dot * ed - sp.Rational(1, 2) * grad


_u_vp_fix = l * (ca - 1) * u_vp                       # l c_alpha u_varphi - l u_varphi
_arg_13 = _arg13
_zeta_x = -_A * _k * cos(_psw) * cos(_arg_13)          # d zeta / d x of (11), n = 1
_phi_w = sp.atan(-_A * _k * sin(_psw) * cos(_arg_13))  # printed (13) row 1 (exact)
_e_r = RS[:, 0]

def _Mb_dot_rb(rates=(phi_b_d, theta_b_d, psi_b_d)) -> sp.Matrix:
    """M_b_dot r_b_dot from the buoy-angle rates, M_b = R_1 M'_1,b R_1^T ((23), (A1) with M_b,23 fixed)."""
    Mt = M_b_translation(phi_b, theta_b, psi_b)
    Md = sum((Mt.diff(a) * w for a, w in zip((phi_b, theta_b, psi_b), rates)), sp.zeros(3, 3))
    return Md * sp.Matrix([x_b_d, y_b_d, z_b_d])


_MBD = _Mb_dot_rb()
_RATES_TEXT = ("drops the buoy-angle-rate terms M_b_dot r_b_dot of the Euler-Lagrange rows (phi_b, theta_b "
               "rates are neglected with (67); psi_b_dot is not)")
_SKEW_A2 = sp.Matrix([[0, P["a66"] * rr_b, -P["a55"] * q_b], [-P["a66"] * rr_b, 0, P["a44"] * p_b],
                      [P["a55"] * q_b, -P["a44"] * p_b, 0]])

_zx_b = _zeta_x.xreplace({xw: x_b, yw: y_b})                         # slopes of (11) at the buoy
_zy_b = (-_A * _k * sin(_psw) * cos(_arg_13)).xreplace({xw: x_b, yw: y_b})
_phi_67 = sp.atan(cos(psi_b) * _zy_b - sin(psi_b) * _zx_b)

ERRATA: dict[str, Erratum] = {e.key: e for e in [
    Erratum("(44) all forces", (
        Part("typesetting", "tau_3 lacks the buoyancy rho_w g Upsilon_im that (D16) and (45c) carry",
             _at((5, 1), {(2, 0): rho_w * g * Upsilon_im})),
        Part("modelling", "tau_5 = l c_alpha u_varphi by virtual work, printed l u_varphi", _at((5, 1), {(4, 0): _u_vp_fix})),
    ), "none: the simulator uses the derived generalized forces"),
    *[Erratum(f"(45{c}) buoy angle rates", (Part("modelling", _RATES_TEXT, _MBD[i, 0]),),
              "by choice: the 'paper' coupling (C1, C2) drops these terms as (41) does; the 'full' coupling keeps them")
      for i, c in enumerate("abc")],
    Erratum("(56) H_cp turning buoy", (
        Part("modelling", "du_b, dv_b are the components of R_z^T r_b_ddot, not the rates of u_b, v_b: "
             "psi_b_dot (-v_b, u_b) is dropped",
             psi_b_d * u_b * _H_cp.diff(dv_b) + psi_b_d * v_b * _M_cp[:, 0]),
    ), "the controller's generated terms_cp keep the paper's yaw-only form (its du_b is R_z^T r_b_ddot); "
       "the plant is not affected"),
    Erratum("(17)-(18)", (
        Part("modelling", "C'_2,b of (18) has J_b only; with M'_2,b = J_b + a_2,b it needs the added inertia "
             "a44, a55, a66 too", sp.Matrix.vstack(sp.zeros(3, 1), _SKEW_A2 * sp.Matrix([p_b, q_b, rr_b]))),
    ), "none: the plant's buoy rotation comes from the kinetic energy with J_b + a_2,b"),
    Erratum("(D16) tau_6-11", (
        Part("modelling", "tau_2,u (a moment in B_u) and tau_2,b (in W) are not generalized forces on the Euler "
             "angles; by virtual work they are R_2,u^T tau_2,u and R_2,b^T R_1,b^T tau_2,b",
             sp.Matrix.vstack((R2u.T - sp.eye(3)) * _tau_2u,
                              (R2(phi_b, theta_b).T * R1b.T - sp.eye(3)) * _tau_2b)),
    ), "none: the simulator uses the derived generalized forces ((27), (21) are written for the moments)"),
    Erratum("(A1)", (
        Part("typesetting", "M_b,23 printed with +a11 (sign)", _buoy_23_fix(P["a11"])),
        Part("modelling", "rotational block is not R_2^T M'_2,b R_2 (the Euler-rate inertia)",
             _rot_block_fix(_A1, P["J_b_xx"] + P["a44"], P["J_b_yy"] + P["a55"], P["J_b_zz"] + P["a66"],
                            phi_b, theta_b)),
    ), "none: the simulator uses the derived M_b; the buoy's roll/pitch are not integrated (67), and its yaw "
       "row has the derived inertia"),
    Erratum("(A2)", (
        Part("typesetting", "D_b,23 printed with +b11 (sign)", _buoy_23_fix(P["b11"])),
        Part("modelling", "rotational block is not R_2^T D'_2,b R_2",
             _rot_block_fix(_A2, P["b44"], P["b55"], P["b66"], phi_b, theta_b)),
    ), "none: the simulator uses the derived D_b"),
    Erratum("(B3)", (
        Part("modelling", "rotational block is not R_2^T J_u R_2 (the Euler-rate inertia)",
             _rot_block_fix(_B3, P["J_u_xx"], P["J_u_yy"], P["J_u_zz"], phi_u, theta_u)),
    ), "none: the simulator uses the derived M_u"),
    Erratum("(C6)", (
        Part("typesetting", "d e_varphi/dt: s_alpha alpha_dot on e_alpha, should be s_alpha varphi_dot",
             _at((3, 3), {(2, 1): sa * (varphi_d - alpha_d)})),
    ), "none (kinematics only)"),
    Erratum("(C7c)", (
        Part("typesetting", "e_varphi component: r varphi_dot c_alpha, should be r varphi_ddot c_alpha",
             _at((3, 1), {(2, 0): r * ca * (varphi_dd - varphi_d)})),
    ), "none (kinematics only)"),
    Erratum("(41) with psi_b rates", (
        Part("modelling", "unstated: drops the psi_b_dot terms of M_b_dot from the buoy's translational rows",
             sp.Matrix.vstack(M_b_translation(phi_b, theta_b, psi_b).diff(psi_b) * psi_b_d
                              * sp.Matrix([x_b_d, y_b_d, z_b_d]), sp.zeros(2, 1))),
    ), "by choice: the 'paper' coupling (C1, C2) keeps this simplification; the 'full' coupling has the "
       "terms (MODEL.md, 'Two couplings')"),
    Erratum("(44)", (
        Part("modelling", "tau_5 = l c_alpha u_varphi by virtual work, printed l u_varphi",
             _at((5, 1), {(4, 0): _u_vp_fix})),
    ), "none: the simulator uses the derived generalized forces"),
    Erratum("(45e)", (
        Part("modelling", "factor 2 missing on the alpha_dot varphi_dot term",
             -m_u * l ** 2 * sa * ca * alpha_d * varphi_d),
        Part("modelling", "spurious gravity term m_u g l c_alpha (G_5 = 0 by (43))", -m_u * g * l * ca),
        Part("modelling", "input l u_varphi, should be l c_alpha u_varphi", -_u_vp_fix),
    ), "none: the simulator uses the derived equations"),
    Erratum("(50)", (
        Part("modelling", "alpha and varphi rows need r u_alpha and r u_varphi",
             _at((3, 1), {(1, 0): -(r - 1) * u_al, (2, 0): -(r - 1) * u_vp})),
    ), "none: the controller uses the derived b_dc = diag(1, r, r) of (51)"),
    Erratum("(D14)", (
        Part("typesetting", "rows alpha, varphi: alpha_dot where varphi_dot belongs (from d s_varphi, c_varphi /dt)",
             _at((5, 1), {(3, 0): m_u * l * sa * (varphi_d - alpha_d) * (sf * x_b_d - cf * y_b_d),
                          (4, 0): m_u * l * ca * (alpha_d - varphi_d) * (cf * x_b_d + sf * y_b_d)})),
    ), "none: cancels against (D15) in (45)"),
    Erratum("(D15)", (
        Part("typesetting", "alpha_dot where varphi_dot belongs (as in (D14))",
             _at((2, 1), {(0, 0): m_u * l * sa * (varphi_d - alpha_d) * (sf * x_b_d - cf * y_b_d),
                          (1, 0): m_u * l * ca * (alpha_d - varphi_d) * (cf * x_b_d + sf * y_b_d)})),
    ), "none: cancels against (D14) in (45)"),
    Erratum("(D16)", (
        Part("modelling", "tau_5 = l c_alpha u_varphi, printed l u_varphi (as (44))",
             _at((5, 1), {(4, 0): _u_vp_fix})),
    ), "none: the simulator uses the derived generalized forces"),
    Erratum("(13)", (
        Part("modelling", "theta_w: sign and a factor c_phi, atan(-c_phi dzeta/dx) for the Euler order of (1)",
             _at((2, 1), {(1, 0): sp.atan(-cos(_phi_w) * _zeta_x) - sp.atan(-_A * _k * cos(_psw) * cos(_arg13))})),
    ), "none: the plant's tilt is derived (water.tangent_angles); its own bug, fixed in issue 16, moved C2's "
       "phi_b by <= 1.5e-4 rad and no metric beyond 1e-3 (MODEL.md)"),
    Erratum("(23)", (
        Part("modelling", "C_b eta_dot = 1/2 M_dot eta_dot is not the Euler-Lagrange Coriolis term "
             "M_dot eta_dot - 1/2 d(eta_dot^T M eta_dot)/d eta", coriolis_23_correction),
    ), "by choice: the 'paper' coupling (C1, C2) drops M_b's angle dependence in the derivatives; the 'full' "
       "coupling has the derived terms (MODEL.md)"),
    Erratum("(62)", (
        Part("typesetting", "quotients by u_z,c and u_1,c printed outside atan and arcsin",
             PRINTED["(62) intended"].expr - PRINTED["(62)"].expr),
    ), "none: the controller uses the derived inverse"),
    Erratum("(21)", (
        Part("modelling", "the rows of Xi_b take tau_2,b, a moment in W (22); as generalized forces on the Euler "
             "angles they need R_2,b^T R_1,b^T tau_2,b (as (D16) tau_9-11)",
             sp.zeros(3, 1).col_join(-(R2(phi_b, theta_b).T * R1b.T - sp.eye(3)) * _tau_2b)),
    ), "none: the simulator uses the derived generalized forces"),
    Erratum("(67)", (
        Part("modelling", "(13) is the tilt of a hull heading along x, with theta_w's sign and c_phi wrong; at "
             "heading psi_b the angles of (1) take the slopes along and across the hull: phi_b = "
             "atan(c_psi_b zeta_y - s_psi_b zeta_x), theta_b = atan(-c_phi_b (c_psi_b zeta_x + s_psi_b zeta_y))",
             sp.Matrix([_phi_67 - _phi_w.xreplace({xw: x_b, yw: y_b}),
                        sp.atan(-cos(_phi_67) * (cos(psi_b) * _zx_b + sin(psi_b) * _zy_b)) - sp.atan(_zx_b)])),
    ), "none: the plant's tilt is derived at the buoy's heading (water.tangent_angles, generated aux tilt_b)"),
    Erratum("(66)", (
        Part("modelling", "second case: UAV body-z balance gives T = (u_1 - m_u g c_phi c_theta - m_u dw_u)/(e_z,u . e_r); "
             "the printed denominator vanishes at alpha = pi/2",
             _at((2, 1), {(1, 0): (u1 - m_u * g * cos(phi_u) * cos(theta_u) - m_u * dw_u) / (R1u[:, 2].dot(_e_r))
                          - PRINTED["(66)"].expr[1, 0]})),
    ), "none: the controller's tension estimate is derived (generated/tension_estimate.casadi)"),
]}

# Notation slips: no value changes, listed apart from the errata above.
NOTATION = [
    ("(22)", "c_phi, s_phi without subscript stand for the tether azimuth varphi (phi is a roll angle elsewhere)"),
    ("(19)", "D_P = [b_1,b, O; O, b_1,b]: b_1,b printed twice, the rotational block is b_2,b (defined in the same line)"),
    ("(45c)", "the immersed volume printed as gamma_im instead of Upsilon_im"),
    ("(A1)", "M_b,46 garbled in our copy (bracket unclosed, c_phi/c_phi); "
             "read as [(J_zz+a66)-(J_xx+a44)] s_theta c_theta / c_phi"),
    ("(5)", "the text after (5) names R_varphi, R_alpha as (C4), (C5) in swapped order"),
    ("(27)", "eta_dot_u written on the left where the Euler rates Xi_dot_u are meant"),
    ("(56)", "Xddot'_1 with X'_1 = [u_b, alpha, varphi]: u_b is a velocity, its 'second derivative' is du_b"),
    ("(62)", "psi_c stands for psi_u,c"),
    ("(D16)", "refers to '(22) and (2.6)': (2.6) is the section of the UAV model, not an equation"),
]
NOTATION += [
    ("(33)", "u_b, v_b here are the buoy's horizontal velocity in W (psi_V is a direction in W: (34), (48)); "
             "elsewhere u_b is the surge velocity in B_b"),
    ("(58)", "the gain map gives the u_b row k'_P = 0 and k'_D = k'_2 on e'_2,1 = u_b - u_b_bar (the proof's "
             "reading of e'_1,1 dot); Section 4.1 writes that proportional gain as k'_P = 25, k'_D = 0"),
]
NOTATION.append(("(17)-(18)", "r_b is both the buoy's position (9) and its body yaw rate in nu_b (18)"))
