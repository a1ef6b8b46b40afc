"""The buoy's hull in and out of the water: which hydrodynamic terms follow its wetting.

The immersed depth h_im = clamp(h_b/2 + zeta - z_b, 0, h_b) of (32) sets the buoyancy and the
wetted sides, and reaches zero continuously when the hull leaves the water. The terms that a
flat-bottomed box owes to its wetted *bottom* -- the heave, roll and pitch added masses a33, a44,
a55 (17), the radiation damping b_1, b_2 (19) and the bottom's share l_b h_b of the skin-friction
area (20) -- do not: the whole bottom is wet as long as any of the hull is under water, and dry
once it is clear. They are multiplied by the hull's wetting W, a mode of the plant like
taut/slack (1 wet, 0 airborne; the parameter ``wet``), constant within a plant step, so that the
Euler-Lagrange terms of each mode are those of a constant M_b. The plant switches W when h_im
reaches zero (``sim.hybrid``): on exit the velocities are kept and the water keeps the kinetic
energy of its added mass; on entry the generated ``slam`` conserves the generalized momentum M v.
The surge, sway and yaw added masses a11, a22, a66 (the water beside the hull) are held through
an excursion: a hull that skims out of the water and back is not stopped sideways (MODEL.md).
"""
from __future__ import annotations

import sympy as sp

from .symbols import P

W = P["wet"]


def immersed_depth(dh: sp.Expr) -> sp.Expr:
    """(32): h_im = clamp(h_b/2 + dh, 0, h_b), dh = zeta - z_b the CG's depth below the surface."""
    return sp.Min(sp.Max(P["h_b"] / 2 + dh, 0), P["h_b"])


def clearance(dh: sp.Expr) -> sp.Expr:
    """Height of the hull's bottom above the water surface, z_b - h_b/2 - zeta (< 0 when immersed)."""
    return -(P["h_b"] / 2 + dh)


def added_mass() -> tuple[sp.Matrix, sp.Matrix]:
    """(17): diag(a11, a22, W a33) and diag(W a44, W a55, a66)."""
    return (sp.diag(P["a11"], P["a22"], W * P["a33"]), sp.diag(W * P["a44"], W * P["a55"], P["a66"]))


def radiation(i: int) -> sp.Expr:
    """(19): W b_ii."""
    return W * P[f"b{i}{i}"]


def wetted_area(h_im: sp.Expr) -> sp.Expr:
    """(20): A_wt = W l_b h_b (bottom) + 2 (l_b + e h_b) h_im (immersed sides), e the plant switch
    ``wetted_end_faces`` (1, the default: the two end faces are wetted too; 0: the authors' code,
    the long sides only; MODEL.md)."""
    return W * P["l_b"] * P["h_b"] + 2 * (P["l_b"] + P["wetted_end_faces"] * P["h_b"]) * h_im
