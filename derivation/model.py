"""Euler-Lagrange model of the tethered UAV-buoy system, from its energies.

Taut: q = [x_b, y_b, z_b, alpha, varphi, phi_u, theta_u, psi_u, phi_b, theta_b, psi_b]
with r = l (Section 2.8). Slack: the same plus r as 12th coordinate, the tension T a force
-T e_r on the UAV and +T e_r on the buoy (Section 3.2.2).

Every term of (39), M q_dd + C q_d + D q_tilde + G = tau, comes from
  K (37): UAV translation r_u = r_b + R_S2C [r, 0, 0]^T (9), UAV rotation with
          Omega_u = R_2,u Xi_u_dot, buoy translation nu_1 = R_1,b^T r_b_dot with M'_1,b,
          buoy rotation omega_b = R_2,b Xi_b_dot with M'_2,b (Section 2.5);
  U (38): gravity of both bodies;
  tau:    generalized forces by virtual work, J^T F for a force at a point and
          R_2^T R_1^T m for a moment m in W (R_2^T m for a moment in the body frame).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import sympy as sp

from . import symbols as S
from .immersion import added_mass, immersed_depth, radiation, wetted_area
from .rotations import R1, R2, Rz, skew, spherical_basis
from .symbols import switch
from .water import current, current_authors, water_velocity, zeta

P = S.P
IDX = {n: i for i, n in enumerate(S.Q_NAMES)}
COUPLED = S.Q_NAMES[:5]
UAV_ROT = ("phi_u", "theta_u", "psi_u")
BUOY_ROT = ("phi_b", "theta_b", "psi_b")


def col(*xs) -> sp.Matrix:
    return sp.Matrix(xs)


@dataclass
class Model:
    """Symbolic model: coordinates, energies, (39) terms and named generalized forces."""
    coords: tuple[sp.Symbol, ...]
    rates: tuple[sp.Symbol, ...]
    accels: tuple[sp.Symbol, ...]
    K: sp.Expr
    U: sp.Expr
    M: sp.Matrix
    C: sp.Matrix              # Christoffel form, C q_d = Coriolis/centrifugal vector
    G: sp.Matrix
    forces: dict[str, sp.Matrix] = field(default_factory=dict)   # named parts of tau
    D: sp.Matrix | None = None          # (39) damping matrix acting on q_tilde (36)
    q_tilde: sp.Matrix | None = None    # (36)
    aux: dict[str, sp.Expr] = field(default_factory=dict)        # kinematics for output

    @property
    def n(self) -> int:
        return len(self.coords)

    def index(self, name: str) -> int:
        return [c.name for c in self.coords].index(name)

    def tau(self, *parts: str) -> sp.Matrix:
        """Sum of the named generalized forces (all when no part is named)."""
        names = parts or tuple(self.forces)
        return sum((self.forces[k] for k in names), sp.zeros(self.n, 1))

    def residual(self, *parts: str) -> sp.Matrix:
        """(35) as M q_dd + C q_d + G - tau(parts): zero along a motion."""
        return self.M * col(*self.accels) + self.C * col(*self.rates) + self.G - self.tau(*parts)


def tidy(e: sp.Expr) -> sp.Expr:
    """Expand, then use cos^2 = 1 - sin^2 where that shortens the expression."""
    e = sp.expand(e)
    pyth = {sp.cos(a) ** 2: 1 - sp.sin(a) ** 2 for a in S.q if e.has(sp.cos(a))}
    if not pyth:
        return e
    s = sp.expand(e.subs(pyth))
    return s if sp.count_ops(s) < sp.count_ops(e) else e


def _christoffel(M: sp.Matrix, coords, rates, frozen=()) -> sp.Matrix:
    """C_ij = sum_k 1/2 (dM_ij/dq_k + dM_ik/dq_j - dM_jk/dq_i) q_d_k; M_dot - 2C is skew.

    ``frozen`` lists (coordinate index, block rows) pairs whose derivative of that block of M
    is dropped (the paper's reduced coupling, see ``build``).
    """
    n = len(coords)
    dM = [M.diff(c) for c in coords]
    for k, rows in frozen:
        for i in rows:
            for j in rows:
                dM[k][i, j] = 0
    C = sp.zeros(n, n)
    for i in range(n):
        for j in range(n):
            C[i, j] = sum(sp.Rational(1, 2) * (dM[k][i, j] + dM[j][i, k] - dM[i][j, k]) * rates[k]
                          for k in range(n) if rates[k] != 0)
    return C


def ittc(u: sp.Expr) -> sp.Expr:
    """(20)'s skin-friction coefficient, the ITTC-1957 line C_S = 0.075 / (log10 Re - 2)^2 with
    Re = |u| l_b / nu_w floored at Re_min."""
    Re = sp.Max(sp.Abs(u) * P["l_b"] / P["nu_w"], P["Re_min"])
    return sp.Rational(75, 1000) / (sp.log(Re, 10) - 2) ** 2


def hydro(nu_rel: sp.Matrix, omega_b: sp.Matrix, h_im: sp.Expr,
          eta_rel: sp.Matrix | None = None) -> tuple[sp.Matrix, sp.Matrix, dict]:
    """D'_b of (19)-(20) in B_b: radiation b_1, b_2 plus skin friction.

    Skin friction (20) with the ITTC-1957 line C_S = 0.075 / (log10 Re - 2)^2,
    Re = |u_tilde| l_b / nu_w floored at Re_min; wetted area = bottom + immersed sides; the
    bottom's share and b_1, b_2 follow the hull's wetting W (``immersion``).
    Rotational skin friction D_S,4-6, "the moments effect of D_S,1-3 over the buoy's surface":
    a rotation rate w moves the hull at station s with w s across the axis whose coefficient
    D_S,j acts there, spread evenly over the length L; the moment is
    int_{-L/2}^{L/2} (D_S,j / L) (w s) s ds = D_S,j L^2 / 12 w. Roll: heave coefficient over the
    beam h_b; pitch: heave over l_b; yaw: sway over l_b.

    Three switches of the authors' plant (MODEL.md): ``skin_friction_per_axis`` takes each axis's
    C_S from that axis's own Reynolds number (the surge one otherwise), ``skin_friction_rotational``
    = 0 drops D_S,4-6 (their model has no rotational skin friction), and ``skin_friction_world_re``
    (which takes precedence over ``skin_friction_per_axis``) replaces (20)'s coefficient by the one
    their Simulink block `6-DOF equations of motion Earth frame/D_1-5/Water Daming` computes
    (authors-code.md, "Buoy drag, as coded"): with eta_rel = r_b_dot - U_water the relative velocity
    in W, Re_i = max(l_b |eta_rel,i| / nu_w, Re_min) per *world* axis i, C_S,i = ITTC(Re_i), and body
    axis i takes world axis i's C_S: D'_ii = |nu_rel,i| C_S,i A_wt rho_w / 2 + b_ii, the force
    -R_b diag(D') R_b^T eta_rel as for (19)-(20). ``eta_rel`` is required for it (the plant passes it;
    without it, e.g. the controller's surge damping, the switch has no term to take).
    """
    l_b, h_b = P["l_b"], P["h_b"]
    A_wt = wetted_area(h_im)
    C_S = ittc(nu_rel[0])
    half = sp.Rational(1, 2) * P["rho_w"] * C_S * A_wt
    per_axis = [sp.Rational(1, 2) * P["rho_w"] * ittc(nu_rel[i]) * A_wt for i in range(3)]
    D_S = [switch("skin_friction_per_axis", per_axis[i], half) * sp.Abs(nu_rel[i]) for i in range(3)]
    s, L = sp.symbols("s L", positive=True)
    lever = sp.integrate(s ** 2, (s, -L / 2, L / 2)) / L           # = L^2 / 12
    rot = [D_S[j] * lever.subs(L, Li) for j, Li in ((2, h_b), (2, l_b), (1, l_b))]
    if eta_rel is not None:
        # each switched term keeps its former expression as the off branch, unchanged
        world = [sp.Rational(1, 2) * P["rho_w"] * ittc(eta_rel[i]) * A_wt * sp.Abs(nu_rel[i]) for i in range(3)]
        rot = [switch("skin_friction_world_re", world[j] * lever.subs(L, Li), r)
               for r, (j, Li) in zip(rot, ((2, h_b), (2, l_b), (1, l_b)))]
        D_S = [switch("skin_friction_world_re", world[i], D_S[i]) for i in range(3)]
    D_S += [switch("skin_friction_rotational", r, 0) for r in rot]
    D1 = sp.diag(*[radiation(i) + D_S[i - 1] for i in (1, 2, 3)])
    D2 = sp.diag(*[radiation(i) + D_S[i - 1] for i in (4, 5, 6)])
    return D1, D2, {"C_S": C_S, "A_wt": A_wt}


def authors_yaw_row(m: "Model", yaw_only: bool = False) -> sp.Expr:
    """The buoy's yaw row as the authors' model integrates it (MODEL.md, "The authors' plant
    variant"), in place of the Lagrange yaw row of (35)/(39): omega_dot = J^-1 (m - omega x J omega),
    third component, with their J: the row
    [J_b,xx, J_b,yy, J_b,zz] plus diag(a44, a55, a66) by implicit expansion, i.e. every row of J
    carries the three inertias and one added mass on its diagonal. Its inverse feeds the body's
    roll and pitch moments into yaw. Scaled by J_eff = 1 / [J^-1]_33 to a moment, as the Lagrange row:
    J_eff (omega_dot_3 - [J^-1 (m - omega x J omega)]_3), omega = R_2 Xi_b_dot.

    ``yaw_only`` (the plant switch ``yaw_only_rotation``): as their block `Rigid Body Torque
    Equations 1` (authors-code.md, "Buoy attitude, as coded"): only omega_z is integrated, omega =
    (0, 0, psi_b_dot), and the moments are taken into the body frame by the yaw-only rotation R_z(psi_b)
    (3), so the wave's roll and pitch never enter the yaw. With phi_b = theta_b = 0 (still water) both
    forms are the same: R_2(0, 0) = I, R_1(0, 0, psi) = R_z(psi)."""
    Jr = [P["J_b_xx"], P["J_b_yy"], P["J_b_zz"]]
    J = sp.Matrix(3, 3, lambda i, j: Jr[j]) + sp.diag(P["a44"], P["a55"], P["a66"])
    row = J.adjugate()[2, :] / J.det()                          # [J^-1]_3,:
    if yaw_only:
        om = sp.Matrix([0, 0, S.psi_b_d])
        om_dot = sp.Matrix([0, 0, S.psi_b_dd])
        rhs = (row * (m.aux["m_b_body_yaw"] - om.cross(J * om)))[0]
        return (om_dot[2] - rhs) / row[2]
    om = m.aux["omega_b"]
    om_dot = sp.Matrix([sum(om[i].diff(v) * a for v, a in zip(m.rates, m.accels))
                        + sum(om[i].diff(c) * v for c, v in zip(m.coords, m.rates)) for i in range(3)])
    rhs = (row * (m.aux["m_b_body"] - om.cross(J * om)))[0]
    return (om_dot[2] - rhs) / row[2]


COUPLINGS = ("full", "paper")


def build(slack: bool = False, coupling: str = "full") -> Model:
    """The taut (11 coordinates) or slack (12) model.

    ``coupling="paper"`` is the reduced coupling the paper simulates (Section 2.8, (41), (21),
    (23)): the buoy's translational inertia M_b(phi_b, theta_b, psi_b) is treated as constant in
    the Euler-Lagrange derivatives, which drops the psi_b_dot terms of M_b_dot from the
    translational rows and the added-mass (Munk) moment from the buoy's rotational rows, and the
    added mass follows the ground velocity as in (17). ``"full"`` keeps everything.
    """
    if coupling not in COUPLINGS:
        raise ValueError(f"coupling must be one of {COUPLINGS}, not {coupling!r}")
    return _build(slack, coupling)


@lru_cache(maxsize=None)
def _build(slack: bool, coupling: str) -> Model:
    q, qd, qdd = list(S.q), list(S.qd), list(S.qdd)
    if slack:
        q, qd, qdd = q + [S.r], qd + [S.r_d], qdd + [S.r_dd]
    rho = S.r if slack else P["l"]
    x_b, y_b, z_b, alpha, varphi, phi_u, theta_u, psi_u, phi_b, theta_b, psi_b = S.q
    m_u, m_b, g = P["m_u"], P["m_b"], P["g"]

    R_s2c = spherical_basis(alpha, varphi)                       # (5)
    e_r = R_s2c[:, 0]
    r_b = col(x_b, y_b, z_b)
    r_u = r_b + R_s2c * col(rho, 0, 0)                           # (9)
    J_u = r_u.jacobian(q)
    J_b = r_b.jacobian(q)
    v_u = J_u * col(*qd)                                         # (10a)
    R1u, R2u = R1(phi_u, theta_u, psi_u), R2(phi_u, theta_u)
    R1b, R2b = R1(phi_b, theta_b, psi_b), R2(phi_b, theta_b)
    Om_u = R2u * col(*S.qd[5:8])
    om_b = R2b * col(*S.qd[8:11])
    rb_d = col(*S.qd[:3])
    nu_1 = R1b.T * rb_d
    J_ud = sp.diag(P["J_u_xx"], P["J_u_yy"], P["J_u_zz"])
    A1, A2 = added_mass()                                         # W a_1, W a_2 (immersion.py)
    M1p = sp.diag(m_b, m_b, m_b) + A1                             # M'_1,b
    M2p = sp.diag(P["J_b_xx"], P["J_b_yy"], P["J_b_zz"]) + A2

    half = sp.Rational(1, 2)
    K_parts = {
        "uav_translation": half * m_u * v_u.dot(v_u),
        "uav_rotation": half * (Om_u.T * J_ud * Om_u)[0],
        # 1/2 nu_1' M'_1,b nu_1, its rigid part m_b written frame-free (|nu_1| = |r_b_dot|)
        "buoy_translation": half * m_b * rb_d.dot(rb_d) + half * (nu_1.T * A1 * nu_1)[0],
        "buoy_rotation": half * (om_b.T * M2p * om_b)[0],
    }
    K = sum(K_parts.values())                                    # (37)
    U = m_b * g * z_b + m_u * g * r_u[2]                         # (38)
    M = sp.hessian(K, qd)
    M = M.applyfunc(tidy)
    frozen = [(q.index(S.q[IDX[a]]), range(3)) for a in BUOY_ROT] if coupling == "paper" else []
    C = _christoffel(M, q, qd, frozen)
    G = sp.Matrix([U.diff(c) for c in q])

    def body_moment_on(R2x, names, m_body) -> sp.Matrix:
        """A body-frame moment as generalized force on the body's Euler angles: R_2^T m."""
        out = sp.zeros(len(q), 1)
        gen = R2x.T * m_body
        for k, nme in enumerate(names):
            out[q.index(S.q[IDX[nme]])] = gen[k]
        return out

    def world_moment_on(R1x, R2x, names, m_w) -> sp.Matrix:
        """A moment in W: R_2^T R_1^T m."""
        return body_moment_on(R2x, names, R1x.T * m_w)

    # UAV: thrust (24)-(25), body torques, aerodynamic drag (29) with the wind U_wd
    f_c = R1u * col(0, 0, S.u1)
    v_rel_u = R1u.T * (v_u - col(S.u_wd, S.v_wd, 0))
    D_u1 = sp.diag(*[P[f"C_u{i}"] * P[f"A_u{i}"] * half * P["rho_a"] * sp.Abs(v_rel_u[i - 1])
                     for i in (1, 2, 3)])
    D_u2 = sp.diag(P["D_u4"], P["D_u5"], P["D_u6"])

    # buoy: water (11)-(16), immersed volume, buoyancy, radiation and skin-friction damping
    U_water = water_velocity(x_b, y_b, z_b)         # (12) + (14); switch stokes_drift_authors
    Dh = zeta(x_b, y_b) - z_b
    h_im = immersed_depth(Dh)
    Ups_im = P["l_b"] * P["h_b"] * h_im
    F_B = col(0, 0, P["rho_w"] * g * Ups_im)
    r_GB = col(P["x_GB"], P["y_GB"], P["z_GB"])
    eta_rel = rb_d - U_water
    nu_rel = R1b.T * eta_rel
    D1b, D2b, hyd = hydro(nu_rel, om_b, h_im, eta_rel)

    # added mass in a current: the fluid's kinetic energy follows the velocity relative to the
    # (steady) current U_c, 1/2 nu_c^T A nu_c with nu_c = R_1,b^T (r_b_dot - U_c); its difference
    # from 1/2 nu_1^T A nu_1 (inside K) enters as the generalized force -(d/dt dK/dq_dot - dK/dq).
    A_add = A1

    def added_mass_current(U_c: sp.Matrix) -> sp.Matrix:
        nu_c = R1b.T * (rb_d - U_c)
        dK = half * ((nu_c.T * A_add * nu_c)[0] - (nu_1.T * A_add * nu_1)[0])
        p_dK = sp.Matrix([dK.diff(v) for v in qd])              # no rate left: no q_dd term
        return -(p_dK.jacobian(q) * col(*qd) - sp.Matrix([dK.diff(c) for c in q]))

    if coupling == "full":    # the switch stokes_drift_authors at the top of each row (current_as_run)
        Q_current = sp.Matrix([switch("stokes_drift_authors", a, b) if a != b else b for a, b in
                               zip(added_mass_current(current_authors()), added_mass_current(current(z_b)))])

    # tether: -T e_r on the UAV, +T e_r on the buoy, at the hinges r_GH (22), (28)
    r_GHb = col(P["x_GH_b"], P["y_GH_b"], P["z_GH_b"])
    r_GHu = col(P["x_GH_u"], P["y_GH_u"], P["z_GH_u"])

    forces = {
        "thrust": J_u.T * f_c,
        "torques": body_moment_on(R2u, UAV_ROT, col(S.u2, S.u3, S.u4)),
        "uav_drag": J_u.T * (R1u * (-D_u1 * v_rel_u)) + body_moment_on(R2u, UAV_ROT, -D_u2 * Om_u),
        "buoyancy": J_b.T * F_B + world_moment_on(R1b, R2b, BUOY_ROT, skew(r_GB) * F_B),
        "hydro": J_b.T * (R1b * (-D1b * nu_rel)) + body_moment_on(R2b, BUOY_ROT, -D2b * om_b),
        "added_mass_current": Q_current if coupling == "full" else sp.zeros(len(q), 1),
        "tether": (J_b.T - J_u.T) * (S.T * e_r)
        + world_moment_on(R1b, R2b, BUOY_ROT, skew(R1b * r_GHb) * (S.T * e_r))
        + body_moment_on(R2u, UAV_ROT, skew(r_GHu) * (R1u.T * (-S.T * e_r))),
    }

    # (39) damping matrix on q_tilde (36): buoy translation and rotation blocks
    n = len(q)
    D = sp.zeros(n, n)
    D[0:3, 0:3] = R1b * D1b * R1b.T
    D[8:11, 8:11] = R2b.T * D2b * R2b
    q_tilde = col(*qd) - col(*U_water, *([0] * (n - 3)))

    # the buoy's body-frame moment of buoyancy, water and tether (the authors' yaw row takes it)
    m_body = (R1b.T * skew(r_GB) * F_B - D2b * om_b + skew(r_GHb) * (R1b.T * (S.T * e_r)))
    # the same with the yaw-only rotation and omega = (0, 0, psi_b_dot) (switch yaw_only_rotation)
    Rzb = Rz(psi_b)
    m_body_yaw = (Rzb.T * skew(r_GB) * F_B - D2b * col(0, 0, S.psi_b_d) + skew(r_GHb) * (Rzb.T * (S.T * e_r)))
    aux = {"m_b_body": m_body, "m_b_body_yaw": m_body_yaw, "F_hydro": R1b * (-D1b * nu_rel),
           "r_u": r_u, "v_u": v_u, "R_S2C": R_s2c, "U_water": U_water, "Upsilon_im": Ups_im,
           "h_im": h_im, "nu_rel": nu_rel, "f_c": f_c, "D1b": D1b, "D2b": D2b, "D_u1": D_u1,
           "M1p": M1p, "M2p": M2p, "R1b": R1b, "R2b": R2b, "R1u": R1u, "R2u": R2u,
           "Omega_u": Om_u, "omega_b": om_b, "zeta": zeta(x_b, y_b), **hyd,
           **{f"K_{k}": v for k, v in K_parts.items()}}
    return Model(tuple(q), tuple(qd), tuple(qdd), K, U, M, C, G, forces, D, q_tilde, aux)
