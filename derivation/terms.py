"""Named pieces of the derived model, in the forms the paper prints them.

Everything here is computed from :mod:`derivation.model` (the Lagrangian) or from the
kinematics; nothing is copied from the paper. Used by the verification and by the
code generator (controller model terms of Section 3).
"""
from __future__ import annotations

from functools import lru_cache

import sympy as sp

from . import symbols as S
from .model import authors_yaw_row, build, hydro, switch, tidy
from .rotations import R1, spherical_basis
from .substitute import replace
from .water import authors_angles, tangent_angles

P = S.P
BUOY_RATES = (S.x_b_d, S.y_b_d, S.z_b_d, S.phi_b_d, S.theta_b_d, S.psi_b_d)
UAV_ANGLE_RATES = (S.phi_u_d, S.theta_u_d, S.psi_u_d)
# spherical components of the UAV's thrust vector, f_u,S = [u_r, u_alpha, u_varphi] (26)
u_r, u_alpha, u_varphi = sp.symbols("u_r u_alpha u_varphi", real=True)


# coordinates the runtime models integrate (Assumption 2 fixes the buoy's roll and pitch)
RED = ("x_b", "y_b", "z_b", "alpha", "varphi", "phi_u", "theta_u", "psi_u", "psi_b")


@lru_cache(maxsize=None)
def reduced_residual(slack: bool, coupling: str = "full") -> tuple[sp.Matrix, tuple[str, ...], list[sp.Symbol]]:
    """Residual of the runtime model, its coordinate names and its unknowns.

    Rows of RED (+ r when slack) of (35), with (67) imposed: the buoy's roll and pitch
    tangent to the water surface, their rates and accelerations zero (Section 2.8). The
    taut model adds the slack model's radial row at r = l, r_dot = r_ddot = 0, whose
    unknown is the tension T; the slack model has T = 0. Linear in the unknowns.
    ``coupling`` selects the full or the paper's reduced coupling (``model.build``). The plant
    switch ``yaw_pitch_coupling`` replaces the yaw row by the authors' (``model.authors_yaw_row``),
    ``yaw_only_rotation`` that row by its yaw-only form; ``attitude_authors`` selects the roll and
    pitch of (67) or the authors' (``on_surface``).
    """
    m = build(slack, coupling)
    names = RED + (("r",) if slack else ())
    R = sp.Matrix(m.residual().extract([m.index(n) for n in names], [0]))
    R[names.index("psi_b")] = switch("yaw_pitch_coupling",
                                     switch("yaw_only_rotation", authors_yaw_row(m, True), authors_yaw_row(m)),
                                     R[names.index("psi_b")])
    by = {s.name: s for s in m.accels}
    unknowns = [by[n + "_dd"] for n in names]
    if slack:
        R = R.xreplace({S.T: 0})
    else:
        ms = build(True, coupling)
        R = R.col_join(sp.Matrix([ms.residual()[ms.index("r")].xreplace({S.r: P["l"], S.r_d: 0, S.r_dd: 0})]))
        unknowns.append(S.T)
    R = replace(R, {S.phi_b_d: 0, S.theta_b_d: 0, S.phi_b_dd: 0, S.theta_b_dd: 0})
    return on_surface(R), names, unknowns


def on_surface(R: sp.Matrix) -> sp.Matrix:
    """(67) in R: the buoy's roll and pitch replaced by the angles that put its z-axis on the surface
    normal (``water.tangent_angles``), or, with the plant switch ``attitude_authors``, by the
    authors' world-frame slopes saturated to +-0.15 rad (``water.authors_angles``). The switch is at
    the top of each entry, so that its off branch is the former expression itself."""
    phi_w, theta_w = tangent_angles(S.x_b, S.y_b, S.psi_b)
    phi_a, theta_a = authors_angles(S.x_b, S.y_b)
    off = replace(R, {S.phi_b: phi_w, S.theta_b: theta_w})
    on = replace(R, {S.phi_b: phi_a, S.theta_b: theta_a})
    return sp.Matrix(R.shape[0], R.shape[1], [switch("attitude_authors", a, b) if a != b else b for a, b in zip(on, off)])


@lru_cache(maxsize=None)
def buoy_inertia() -> sp.Matrix:
    """M_b in W (Appendix A), the Hessian of the buoy's kinetic energy."""
    m = build(False)
    K_b = m.aux["K_buoy_translation"] + m.aux["K_buoy_rotation"]
    return sp.hessian(K_b, BUOY_RATES).applyfunc(tidy)


@lru_cache(maxsize=None)
def uav_inertia() -> sp.Matrix:
    """M_u in W (Appendix B): m_u I for r_u_dot, and the Euler-rate block of the rotation."""
    m = build(False)
    v = sp.symbols("vx vy vz", real=True)
    K_u = sp.Rational(1, 2) * P["m_u"] * sum(c * c for c in v) + m.aux["K_uav_rotation"]
    return sp.hessian(K_u, v + UAV_ANGLE_RATES).applyfunc(tidy)


@lru_cache(maxsize=None)
def buoy_damping() -> sp.Matrix:
    """D_b in W (A2), (23): the damping matrix of the buoy on [r_b, Xi_b] rates."""
    D = build(False).D
    idx = (0, 1, 2, 8, 9, 10)
    return sp.Matrix(6, 6, lambda i, j: D[idx[i], idx[j]])


def spherical_rates() -> dict[str, sp.Matrix]:
    """(C6), (C7b), (C7c): time derivatives of the spherical frame, on that frame."""
    a, f = S.alpha, S.varphi
    B = spherical_basis(a, f)
    chain = {S.r: S.r_d, S.r_d: S.r_dd, a: S.alpha_d, S.alpha_d: S.alpha_dd, f: S.varphi_d, S.varphi_d: S.varphi_dd}

    def ddt(X: sp.Matrix) -> sp.Matrix:
        return sum((X.diff(s) * sd for s, sd in chain.items()), sp.zeros(*X.shape))

    rel = S.r * B[:, 0]
    vel = ddt(rel)
    return {"C6": (B.T * ddt(B)).T.applyfunc(sp.simplify),
            "C7b": (B.T * vel).applyfunc(sp.simplify),
            "C7c": (B.T * ddt(vel)).applyfunc(sp.simplify)}


@lru_cache(maxsize=None)
def uav_relative_rows(spherical_input: bool = False) -> sp.Matrix:
    """Rows r, alpha, varphi of the slack model in the scaling of (50): the varphi row is
    divided by cos(alpha). The buoy's accelerations stay symbolic (x_b_dd, ...).

    With ``spherical_input`` the thrust is the vector R_S2C [u_r, u_alpha, u_varphi].
    """
    m = build(True)
    res = m.residual("tether")
    if spherical_input:
        J_u = m.aux["r_u"].jacobian(m.coords)
        res -= J_u.T * (spherical_basis(S.alpha, S.varphi) * sp.Matrix([u_r, u_alpha, u_varphi]))
    else:
        res -= m.forces["thrust"]
    rows = sp.Matrix([res[m.index("r")], res[m.index("alpha")], res[m.index("varphi")] / sp.cos(S.alpha)])
    return rows.applyfunc(lambda e: sp.trigsimp(sp.expand(e)))      # what simplify gave, in half the time


def kinetic_form(rows: sp.Matrix, accels: list[sp.Symbol], inputs: list[sp.Symbol]) -> dict[str, sp.Matrix]:
    """Split rows R = M X_dd - Phi T - H - b U (= 0) into M, Phi, H, b, as in (51)/(56)."""
    Mx = rows.jacobian(accels)
    Phi = -rows.jacobian([S.T])
    b = -rows.jacobian(inputs)
    H = (Mx * sp.Matrix(accels) - Phi * S.T - b * sp.Matrix(inputs) - rows).applyfunc(
        lambda e: sp.simplify(sp.expand(e)))
    return {"M": Mx.applyfunc(sp.simplify), "Phi": Phi, "H": H, "b": b.applyfunc(sp.simplify)}


du_b, dv_b = sp.symbols("du_b dv_b", real=True)   # buoy body-frame surge/sway accelerations


@lru_cache(maxsize=None)
def decoupled_terms() -> dict[str, sp.Matrix]:
    """(51): M_dc, Phi_dc, H_dc, b_dc of the UAV's motion relative to the buoy."""
    return kinetic_form(uav_relative_rows(True), [S.r_dd, S.alpha_dd, S.varphi_dd], [u_r, u_alpha, u_varphi])


@lru_cache(maxsize=None)
def coupled_terms() -> dict[str, sp.Matrix]:
    """(55)-(56): taut rows (r_d = r_dd = 0) with the buoy's horizontal acceleration
    written as R_z(psi_b) [du_b, dv_b] (the yaw-only transform of Section 3.2.3)."""
    rows = uav_relative_rows(True).subs({S.r_d: 0, S.r_dd: 0})
    c, s = sp.cos(S.psi_b), sp.sin(S.psi_b)
    rows = rows.subs({S.x_b_dd: c * du_b - s * dv_b, S.y_b_dd: s * du_b + c * dv_b})
    return kinetic_form(rows, [du_b, S.alpha_dd, S.varphi_dd], [u_r, u_alpha, u_varphi])


def thrust_inverse() -> tuple[sp.Matrix, sp.Matrix]:
    """(62): thrust magnitude and tilt from U_C = R_1(phi, theta, psi)[0, 0, u_1].

    Returns the input symbols [u_xc, u_yc, u_zc, psi_c] and the recovered [u1, phi, theta]:
    u_x s_psi - u_y c_psi = u1 s_phi c_theta, u_x c_psi + u_y s_psi = u1 s_theta, u_z = u1 c_phi c_theta.
    """
    ux, uy, uz, psi = sp.symbols("u_xc u_yc u_zc psi_c", real=True)
    u1 = sp.sqrt(ux ** 2 + uy ** 2 + uz ** 2)
    s_phi_c_th = ux * sp.sin(psi) - uy * sp.cos(psi)     # = u1 sin(phi) cos(theta)
    s_th = ux * sp.cos(psi) + uy * sp.sin(psi)            # = u1 sin(theta)
    return sp.Matrix([ux, uy, uz, psi]), sp.Matrix([u1, sp.atan(s_phi_c_th / uz), sp.asin(s_th / u1)])


def thrust_world(u1: sp.Expr, phi: sp.Expr, theta: sp.Expr, psi: sp.Expr) -> sp.Matrix:
    """(24): f_u,C = R_1 [0, 0, u_1]."""
    return R1(phi, theta, psi) * sp.Matrix([0, 0, u1])


def yaw_frame_velocity() -> sp.Matrix:
    """[u_b, v_b]: the buoy's horizontal velocity in its yaw-only frame, R_z(psi_b)^T r_b_dot (3)."""
    c, s = sp.cos(S.psi_b), sp.sin(S.psi_b)
    return sp.Matrix([c * S.x_b_d + s * S.y_b_d, -s * S.x_b_d + c * S.y_b_d])


u_b, dw_u, Dp_b_11, h_im = sp.symbols("u_b dw_u Dp_b_11 h_im", real=True)


def tension_estimates() -> sp.Matrix:
    """(66), derived: [from the buoy's surge balance, from the UAV's body-z balance].

    Surge (flat buoy, yaw-only frame, Section 3.2.3): (m_b + a11) du_b + D'_b,11 u_b = T e_x . e_r.
    UAV body z: m_u dw_u = u1 - m_u g (e_z . z) - T (e_z,u . e_r), with dw_u = e_z,u . r_u_ddot;
    regular at alpha = pi/2, where the surge form is singular.
    """
    m = build(False)
    B = spherical_basis(S.alpha, S.varphi)
    flat = {S.phi_b: 0, S.theta_b: 0}
    R1b = m.aux["R1b"].xreplace(flat)
    e_x = R1b[:, 0]
    M_bt = buoy_inertia()[:3, :3].xreplace(flat)
    T_surge = ((e_x.T * M_bt * R1b * sp.Matrix([du_b, 0, 0]))[0] + Dp_b_11 * u_b) / e_x.dot(B[:, 0])
    e_z = R1(S.phi_u, S.theta_u, S.psi_u)[:, 2]
    T_uav = (S.u1 - P["m_u"] * P["g"] * e_z[2] - P["m_u"] * dw_u) / e_z.dot(B[:, 0])
    return sp.Matrix([sp.simplify(T_surge), T_uav])


def buoy_from_uav() -> tuple[list[sp.Symbol], sp.Matrix, sp.Matrix]:
    """(9)-(10): the buoy's position and velocity from the UAV's and the tether's.

    r_b = r_u - R_S2C [r, 0, 0] and v_b its time derivative, with r, alpha, varphi functions of
    time. Returns the inputs [r_u (3), v_u (3), r, alpha, varphi, r_d, alpha_d, varphi_d], r_b, v_b.
    """
    r_u, v_u = sp.Matrix(sp.symbols("x_u y_u z_u", real=True)), sp.Matrix(sp.symbols("xdot_u ydot_u zdot_u", real=True))
    q, q_d = [S.r, S.alpha, S.varphi], [S.r_d, S.alpha_d, S.varphi_d]
    arm = spherical_basis(S.alpha, S.varphi) * sp.Matrix([S.r, 0, 0])
    r_b = r_u - arm
    v_b = v_u - arm.jacobian(q) * sp.Matrix(q_d)
    return [*r_u, *v_u, *q, *q_d], r_b, v_b


def surge_damping() -> sp.Expr:
    """D'_b,11 of (19)-(20) at surge speed u_b and immersed depth h_im (no sway, heave, rotation)."""
    D1, _, _ = hydro(sp.Matrix([u_b, 0, 0]), sp.zeros(3, 1), h_im)
    return D1[0, 0]
