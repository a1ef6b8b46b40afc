"""Physical parameters: Table 1 of the paper as the default, by the names of the model.

Values the paper leaves open are marked; MODEL.md gives the reason for each.
"""
from __future__ import annotations

TABLE1: dict[str, float] = {
    "m_u": 5.0, "J_u_xx": 0.16, "J_u_yy": 0.16, "J_u_zz": 0.22,
    "m_b": 12.5, "J_b_xx": 0.07, "J_b_yy": 0.21, "J_b_zz": 0.21,
    "a11": 0.625, "a22": 19.6, "a33": 12.5, "a44": 0.065, "a55": 0.068, "a66": 0.105,
    "b11": 0.0, "b22": 0.0, "b33": 27.5, "b44": 0.0, "b55": 0.0, "b66": 0.0,
    "l": 7.0, "g": 9.81, "rho_w": 1000.0, "rho_a": 1.22,
    "nu_w": 1.787e-6,                       # not in Table 1: kinematic viscosity of water
    "l_b": 0.8, "h_b": 0.25,
    "x_GH_b": 0.4, "y_GH_b": 0.0, "z_GH_b": 0.0,
    "x_GH_u": 0.0, "y_GH_u": 0.0, "z_GH_u": 0.0,
    "x_GB": 0.0, "y_GB": 0.0, "z_GB": 0.0,  # not in Table 1: centre of buoyancy below CG
    "C_u1": 0.2, "C_u2": 0.2, "C_u3": 0.2, "A_u1": 0.08, "A_u2": 0.08, "A_u3": 0.1,
    "D_u4": 0.0, "D_u5": 0.0, "D_u6": 0.0,  # not in Table 1: UAV rotational damping
    "Re_min": 1.0e5,                        # not in Table 1: floor of the ITTC-1957 line
}
