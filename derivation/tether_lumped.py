"""A tether with mass, stretch and drag: the lumped-mass line (issue 26, beyond the paper).

The paper's tether is massless and inextensible (a rigid link when taut, no force when slack).
Here it is a line of N segments between N + 1 nodes, node 0 at the buoy's hinge (end a), node N
at the UAV's (end b), the N - 1 interior nodes free, as in the lumped-mass mooring model of
Hall & Goupee 2015 ("Validation of a lumped-mass mooring line model with DeepCwind semisubmersible
model test data", the model of MoorDyn). Per segment of unstretched length L_s = L / N:
  strain eps = |r_b - r_a| / L_s - 1, strain rate eps_d = (r_b - r_a).(v_b - v_a) / (|r_b - r_a| L_s),
  tension T = max(EA eps + BA eps_d, 0) while eps > 0, else 0 (a line does not push), along the
  segment; BA is the internal damping in N s (Hall & Goupee's C_int A).
Per node, with the length it stands for (L_s inside, L_s / 2 at an end) and the medium at the node
(water below the surface zeta(x, y, t) of (11), air above; the whole share takes the node's medium):
  weight -w l g and buoyancy rho g (pi d^2 / 4) l, vertical;
  Morison drag on the velocity relative to the medium (water: orbital velocity plus current (12),
  (14); air: the wind U_wd), split along the node's tangent q (the mean direction of its two
  segments, the segment's direction at an end): -1/2 rho C_dn d l |v_p| v_p normal and
  -1/2 rho C_dt pi d l |v_q| v_q tangential (the tangential drag on the surface pi d l).
No added mass, no bending stiffness, no seabed. Everything is in W (z up, mean sea level z = 0).
"""
from __future__ import annotations

import sympy as sp

from . import symbols as S
from .rotations import R1, spherical_basis
from .terms import RED, on_surface
from .water import water_velocity, zeta

P = S.P
# the line's parameters, in the order of the generated functions' input ``line``
LINE_PARAM_NAMES = ("L", "EA", "BA", "w", "d", "C_dn", "C_dt")
LINE = {n: sp.Symbol(n + "_line", positive=True) for n in LINE_PARAM_NAMES}
_HALF = sp.Rational(1, 2)


def vec(name: str) -> sp.Matrix:
    """A 3-vector of real symbols name_x, name_y, name_z."""
    return sp.Matrix(sp.symbols(f"{name}_x {name}_y {name}_z", real=True))


def norm(v: sp.Matrix) -> sp.Expr:
    return sp.sqrt(v.dot(v))


def strain(r_a: sp.Matrix, r_b: sp.Matrix, L_s: sp.Expr) -> sp.Expr:
    """eps = |r_b - r_a| / L_s - 1 of a segment of unstretched length L_s."""
    return norm(r_b - r_a) / L_s - 1


def segment_tension(r_a: sp.Matrix, r_b: sp.Matrix, v_a: sp.Matrix, v_b: sp.Matrix, L_s: sp.Expr) -> sp.Expr:
    """The segment's tension: axial stiffness and internal damping (Hall & Goupee 2015, MoorDyn),
    max(EA eps + BA eps_d, 0) while stretched, 0 while slack (no compression)."""
    d, d_d = r_b - r_a, v_b - v_a
    eps = strain(r_a, r_b, L_s)
    eps_d = d.dot(d_d) / (norm(d) * L_s)
    return sp.Piecewise((sp.Max(LINE["EA"] * eps + LINE["BA"] * eps_d, 0), eps > 0), (0, True))


def segment_force(r_a: sp.Matrix, r_b: sp.Matrix, v_a: sp.Matrix, v_b: sp.Matrix, L_s: sp.Expr) -> sp.Matrix:
    """The force of the segment on its node a, T (r_b - r_a) / |r_b - r_a| (on node b its opposite)."""
    d = r_b - r_a
    return segment_tension(r_a, r_b, v_a, v_b, L_s) * d / norm(d)


def wet(r: sp.Matrix) -> sp.Expr:
    """The node's medium: water below the sea surface (11) at its (x, y), air at or above it."""
    return r[2] < zeta(r[0], r[1])


def medium(r: sp.Matrix) -> tuple[sp.Expr, sp.Matrix]:
    """Density and velocity of the medium at r: water (12) + (14) below the surface, the wind above."""
    U_w = water_velocity(r[0], r[1], r[2])
    U_a = sp.Matrix([S.u_wd, S.v_wd, 0])
    rho = sp.Piecewise((P["rho_w"], wet(r)), (P["rho_a"], True))
    return rho, sp.Matrix([sp.Piecewise((a, wet(r)), (b, True)) for a, b in zip(U_w, U_a)])


def node_load(r: sp.Matrix, v: sp.Matrix, q: sp.Matrix, l: sp.Expr) -> sp.Matrix:
    """Weight, buoyancy and Morison drag of a node that stands for the length l of line, q its unit
    tangent (Hall & Goupee 2015: the drag at the nodes, normal on d l, tangential on pi d l)."""
    rho, U = medium(r)
    d, g = LINE["d"], P["g"]
    vertical = (-LINE["w"] + rho * sp.pi * d ** 2 / 4) * l * g
    v_rel = v - U
    v_q = v_rel.dot(q) * q
    v_p = v_rel - v_q
    drag = (-_HALF * rho * LINE["C_dn"] * d * l * norm(v_p) * v_p
            - _HALF * rho * LINE["C_dt"] * sp.pi * d * l * norm(v_q) * v_q)
    return sp.Matrix([0, 0, vertical]) + drag


def elastic_energy(r_a: sp.Matrix, r_b: sp.Matrix, L_s: sp.Expr) -> sp.Expr:
    """1/2 EA L_s max(eps, 0)^2: the potential of the segment's stiffness (its force is -grad)."""
    eps = strain(r_a, r_b, L_s)
    return _HALF * LINE["EA"] * L_s * sp.Max(eps, 0) ** 2


def gravity_energy(r: sp.Matrix, l: sp.Expr) -> sp.Expr:
    """The potential of weight and buoyancy of a node standing for the length l:
    w l g z - g (pi d^2 / 4) l (rho_a z + (rho_w - rho_a) min(z - zeta, 0)); the potential of
    ``node_load``'s vertical force exactly when the surface is flat and still (zeta = 0)."""
    V = sp.pi * LINE["d"] ** 2 / 4 * l
    z = r[2]
    return (LINE["w"] * l * P["g"] * z
            - P["g"] * V * (P["rho_a"] * z + (P["rho_w"] - P["rho_a"]) * sp.Min(z - zeta(r[0], r[1]), 0)))


def hinges() -> dict[str, sp.Matrix]:
    """The tether's hinge points in W as the slack model's kinematics place them, with the hinge
    offsets r_GH: the buoy's r_b + R_1,b r_GH,b and the UAV's r_u + R_1,u r_GH,u, r_u from (9); the
    Jacobians of both in the slack coordinates q = [Q_NAMES, r] (virtual work: a force F at the
    hinge is the generalized force J^T F); and the centres of gravity r_b, r_u with theirs."""
    q = list(S.q) + [S.r]
    r_b = sp.Matrix([S.x_b, S.y_b, S.z_b])
    r_u = r_b + spherical_basis(S.alpha, S.varphi) * sp.Matrix([S.r, 0, 0])
    H_b = r_b + R1(S.phi_b, S.theta_b, S.psi_b) * sp.Matrix([P["x_GH_b"], P["y_GH_b"], P["z_GH_b"]])
    H_u = r_u + R1(S.phi_u, S.theta_u, S.psi_u) * sp.Matrix([P["x_GH_u"], P["y_GH_u"], P["z_GH_u"]])
    return {"H_b": H_b, "H_u": H_u, "J_b": H_b.jacobian(q), "J_u": H_u.jacobian(q),
            "G_b": r_b, "G_u": r_u, "J_Gb": r_b.jacobian(q), "J_Gu": r_u.jacobian(q)}


def _at_centres(centre: sp.Matrix, hinge: sp.Matrix) -> sp.Matrix:
    return sp.Matrix([S.switch("tether_at_centres", c, h) for c, h in zip(centre, hinge)])


def reduced_hinges() -> tuple[dict[str, sp.Matrix], tuple[str, ...]]:
    """The line's ends on the runtime slack model's coordinates RED + r (Assumption 2 / (67): the buoy's
    roll and pitch on the surface, their rates zero, as in ``terms.reduced_residual``): positions
    H_b, H_u and velocities J q_dot, and the generalized forces of the forces F_b, F_u (symbols ``F_b_*``,
    ``F_u_*``) that the line exerts at the buoy's and the UAV's hinge, Q = J_b^T F_b + J_u^T F_u,
    in the rows of the reduced coordinates. The ends are the hinges, or with the switch
    ``tether_at_centres`` the centres of gravity, where the rigid tether's kinematics (C9) put it; its
    force still acts at the hinge (the moment r_GH x F of (22), (28)), so Q is the same."""
    h = hinges()
    names = RED + ("r",)
    q, qd = list(S.q) + [S.r], list(S.qd) + [S.r_d]
    rows = [q.index(next(s for s in q if s.name == n)) for n in names]
    F_b, F_u = vec("F_b"), vec("F_u")
    Q = (h["J_b"].T * F_b + h["J_u"].T * F_u).extract(rows, [0])
    zero_tilt_rates = {S.phi_b_d: 0, S.theta_b_d: 0}
    out = {"Q": Q}
    for end in ("b", "u"):
        H = _at_centres(h[f"G_{end}"], h[f"H_{end}"])
        v = _at_centres(h[f"J_G{end}"] * sp.Matrix(qd), h[f"J_{end}"] * sp.Matrix(qd))
        out[f"H_{end}"], out[f"v_H_{end}"] = H, v.xreplace(zero_tilt_rates)
    return {k: on_surface(v) for k, v in out.items()}, names
