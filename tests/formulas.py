"""Independent truth for the tests: a few of the paper's formulas written out by hand in numpy,
never imported by the package (which takes them from the generated model)."""
from __future__ import annotations

import numpy as np


def R1(phi: float, theta: float, psi: float) -> np.ndarray:
    """(1): Z-X-Y Euler angles, body -> W."""
    cz, sz, cx, sx, cy, sy = np.cos(psi), np.sin(psi), np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta)
    Rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    Rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    Ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    return Rz @ Rx @ Ry


def skin_friction_factor(u: float, h_im: float, P: dict) -> float:
    """(20): D_S,1 / |u| = rho_w C_S A_wt / 2, the ITTC-1957 line with its Re floor and the wetted
    area as MODEL.md documents them; the surge force is this times |u| u."""
    Re = max(abs(u) * P["l_b"] / P["nu_w"], P["Re_min"])
    C_S = 0.075 / (np.log10(Re) - 2) ** 2
    A_wt = P["l_b"] * P["h_b"] + 2 * (P["l_b"] + P["h_b"]) * h_im
    return 0.5 * P["rho_w"] * C_S * A_wt


def elastic_catenary(span: tuple[float, float], L: float, w: float, EA: float):
    """The elastic catenary (Irvine, "Cable Structures", 1981) of a line of unstretched length L, weight w
    per unstretched length (N/m, net of buoyancy) and axial stiffness EA hung from end a at the origin to
    end b at span = (horizontal, vertical); s is the unstretched arc length from a, H the horizontal
    tension, V_a the vertical component of the tension at a (the line pulls end a by (H, V_a)):
    x(s) = H s / EA + H / w (asinh(V(s) / H) - asinh(V_a / H)),
    z(s) = (V_a s + w s^2 / 2) / EA + H / w (sqrt(1 + (V(s) / H)^2) - sqrt(1 + (V_a / H)^2)),
    V(s) = V_a + w s, tension sqrt(H^2 + V(s)^2). Solved for H, V_a by scipy. Returns (H, V_a, shape),
    shape(s) -> (x, z, tension)."""
    from scipy.optimize import fsolve

    def shape(s, H, Va):
        V = Va + w * s
        x = H * s / EA + H / w * (np.arcsinh(V / H) - np.arcsinh(Va / H))
        z = (Va * s + 0.5 * w * s ** 2) / EA + H / w * (np.sqrt(1 + (V / H) ** 2) - np.sqrt(1 + (Va / H) ** 2))
        return x, z, np.hypot(H, V)

    def residual(u):
        x, z, _ = shape(L, np.exp(u[0]), u[1])
        return [x - span[0], z - span[1]]
    u = fsolve(residual, [np.log(w * L), -w * L / 2], xtol=1e-13)
    assert np.abs(residual(u)).max() < 1e-9, "the elastic catenary did not solve"
    H, Va = float(np.exp(u[0])), float(u[1])
    return H, Va, lambda s: shape(s, H, Va)


# Hulme, A. (1982), "The wave forces acting on a floating hemisphere undergoing forced periodic
# oscillations", J. Fluid Mech. 121, 443-463: heave added mass A33 / (rho V) and damping B33 / (rho V omega),
# V = 2/3 pi a^3, against K a = omega^2 a / g (deep water), as tabulated from the paper's heave table.
HULME_HEAVE = np.array([  # K a, added mass, damping
    (0.1, 0.8627, 0.1816), (0.2, 0.7938, 0.2793), (0.4, 0.6452, 0.3410), (0.6, 0.5381, 0.3271),
    (0.8, 0.4698, 0.2899), (1.0, 0.4284, 0.2484), (1.4, 0.3924, 0.1756), (2.0, 0.3884, 0.1031),
    (2.5, 0.3988, 0.0674), (3.0, 0.4111, 0.0452),
])
