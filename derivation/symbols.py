"""Every symbol of the model, named once.

Generalized coordinates follow Section 2.8: q = [x_b, y_b, z_b, alpha, varphi,
phi_u, theta_u, psi_u, phi_b, theta_b, psi_b]; the slack variant adds r (Section 3.2.2).
Rates carry the suffix ``_d`` and accelerations ``_dd`` (``alpha_d`` is d(alpha)/dt).
"""
from __future__ import annotations

import sympy as sp

Q_NAMES = ("x_b", "y_b", "z_b", "alpha", "varphi",
           "phi_u", "theta_u", "psi_u", "phi_b", "theta_b", "psi_b")


def _syms(names: tuple[str, ...], suffix: str = "") -> tuple[sp.Symbol, ...]:
    return tuple(sp.Symbol(n + suffix, real=True) for n in names)


q = _syms(Q_NAMES)
qd = _syms(Q_NAMES, "_d")
qdd = _syms(Q_NAMES, "_dd")
(x_b, y_b, z_b, alpha, varphi, phi_u, theta_u, psi_u, phi_b, theta_b, psi_b) = q
(x_b_d, y_b_d, z_b_d, alpha_d, varphi_d,
 phi_u_d, theta_u_d, psi_u_d, phi_b_d, theta_b_d, psi_b_d) = qd
(x_b_dd, y_b_dd, z_b_dd, alpha_dd, varphi_dd,
 phi_u_dd, theta_u_dd, psi_u_dd, phi_b_dd, theta_b_dd, psi_b_dd) = qdd

# radial UAV-buoy distance, the 12th coordinate of the slack model (Section 3.2.2)
r, r_d, r_dd = (sp.Symbol(n, real=True) for n in ("r", "r_d", "r_dd"))

t = sp.Symbol("t", real=True)

# inputs: thrust and body torques, Section 2.2; tether tension (a force in the slack model)
u1, u2, u3, u4 = (sp.Symbol(n, real=True) for n in ("u1", "u2", "u3", "u4"))
T = sp.Symbol("T", real=True)

# physical parameters (Table 1 and Section 2); order fixes the parameter vector p
PARAM_NAMES = (
    "m_u", "J_u_xx", "J_u_yy", "J_u_zz",           # UAV mass and inertia
    "m_b", "J_b_xx", "J_b_yy", "J_b_zz",           # buoy mass and inertia
    "a11", "a22", "a33", "a44", "a55", "a66",       # added mass, a_1 and a_2
    "b11", "b22", "b33", "b44", "b55", "b66",       # radiation damping, b_1 and b_2
    "l", "g", "rho_w", "rho_a", "nu_w",
    "l_b", "h_b",                                    # cuboid hull l_b x h_b x h_b
    "x_GH_b", "y_GH_b", "z_GH_b",                    # tether hinge on the buoy, B_b
    "x_GH_u", "y_GH_u", "z_GH_u",                    # tether hinge on the UAV, B_u
    "x_GB", "y_GB", "z_GB",                          # buoy CG to centre of buoyancy, W
    "C_u1", "C_u2", "C_u3", "A_u1", "A_u2", "A_u3",  # UAV drag (29)
    "D_u4", "D_u5", "D_u6",                          # UAV rotational damping D'_2,u
    "Re_min",                                        # floor of the ITTC-1957 line
    "wet",                                           # hull wetting W: 1 wet, 0 airborne (immersion.py)
    # switches of the authors' plant (0 off, 1 on; MODEL.md, "The authors' plant variant")
    "yaw_pitch_coupling",                            # their yaw row, J's implicit expansion
    "skin_friction_per_axis",                        # C_S of each body axis from its own Re
    "skin_friction_rotational",                      # the moments D_S,4-6 (1: on, the default)
    "wetted_end_faces",                              # the end faces in the wetted area (1: on, the default)
    "skin_friction_world_re",                        # C_S of each axis from the world-frame axis's Re
    "attitude_authors",                              # buoy roll/pitch: world-frame slopes, saturated
    "yaw_only_rotation",                             # their yaw row with omega = (0, 0, psi_b_dot), R_z(psi_b)
    "stokes_drift_authors",                          # U_s = A^2 omega k e^(-0.1 k), at a fixed depth
    # a switch of the lumped-mass tether (tether_lumped.py; not in the paper, whose tether is rigid)
    "tether_at_centres",                             # the line's ends at the centres of gravity, as (C9)
    # thresholds of the hybrid plant's tether switching (sim/hybrid.py; the derivation does not use them)
    "taut_margin",                                   # slack -> taut once r >= l + taut_margin (m)
    "slack_tension",                                 # taut -> slack once T < slack_tension (N)
)
SWITCHES = ("yaw_pitch_coupling", "skin_friction_per_axis", "skin_friction_rotational", "wetted_end_faces",
            "skin_friction_world_re", "attitude_authors", "yaw_only_rotation", "stokes_drift_authors",
            "tether_at_centres")
P = {n: sp.Symbol(n, positive=True) if n not in (
    "x_GH_b", "y_GH_b", "z_GH_b", "x_GH_u", "y_GH_u", "z_GH_u", "x_GB", "y_GB", "z_GB", "wet", "slack_tension", *SWITCHES)
    else sp.Symbol(n, real=True) for n in PARAM_NAMES}
p = tuple(P[n] for n in PARAM_NAMES)


def switch(name: str, on: sp.Expr, off: sp.Expr) -> sp.Expr:
    """``on`` where the plant switch ``name`` (a parameter, SWITCHES) is set (> 1/2), else ``off``;
    a Piecewise, so that with the switch off the generated code computes ``off`` exactly."""
    return sp.Piecewise((on, P[name] > sp.Rational(1, 2)), (off, True))

# environment: N_WAVES wave components (11), current (16), wind (Section 2.6).
# Unused wave components have A_n = omega_n = 0.
N_WAVES = 4
A_w = tuple(sp.Symbol(f"A_{n}", nonnegative=True) for n in range(1, N_WAVES + 1))
omega_w = tuple(sp.Symbol(f"omega_{n}", nonnegative=True) for n in range(1, N_WAVES + 1))
psi_w = tuple(sp.Symbol(f"psi_w{n}", real=True) for n in range(1, N_WAVES + 1))
sigma_w = tuple(sp.Symbol(f"sigma_{n}", real=True) for n in range(1, N_WAVES + 1))
U_1, psi_1 = sp.Symbol("U_1", nonnegative=True), sp.Symbol("psi_1", real=True)
u_wd, v_wd = sp.Symbol("u_wd", real=True), sp.Symbol("v_wd", real=True)
ENV = A_w + omega_w + psi_w + sigma_w + (U_1, psi_1, u_wd, v_wd)
ENV_NAMES = tuple(s.name for s in ENV)
