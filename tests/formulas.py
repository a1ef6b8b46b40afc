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
