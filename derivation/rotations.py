"""Rotations built from elementary axis rotations, not copied from the paper.

(1): R_1 = R_z(psi) R_x(phi) R_y(theta) (the paper's Euler order, Z-X-Y);
(2): R_2 maps Euler rates to the body angular velocity, derived from R_1^T dR_1/dt;
(5), (C4)-(C5): the spherical frame of Fig. 2, whose columns are e_r, e_alpha, e_varphi
derived from the angle definitions (4).
"""
from __future__ import annotations

from functools import lru_cache

import sympy as sp


def Rx(a: sp.Expr) -> sp.Matrix:
    return sp.Matrix([[1, 0, 0], [0, sp.cos(a), -sp.sin(a)], [0, sp.sin(a), sp.cos(a)]])


def Ry(a: sp.Expr) -> sp.Matrix:
    return sp.Matrix([[sp.cos(a), 0, sp.sin(a)], [0, 1, 0], [-sp.sin(a), 0, sp.cos(a)]])


def Rz(a: sp.Expr) -> sp.Matrix:
    """(3): yaw-only rotation from a body frame to W."""
    return sp.Matrix([[sp.cos(a), -sp.sin(a), 0], [sp.sin(a), sp.cos(a), 0], [0, 0, 1]])


def R1(phi: sp.Expr, theta: sp.Expr, psi: sp.Expr) -> sp.Matrix:
    """(1): body frame to W, Z-X-Y Euler order."""
    return Rz(psi) * Rx(phi) * Ry(theta)


def vee(S: sp.Matrix) -> sp.Matrix:
    """Vector of a skew-symmetric matrix."""
    return sp.Matrix([S[2, 1], S[0, 2], S[1, 0]])


def skew(v: sp.Matrix) -> sp.Matrix:
    return sp.Matrix([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


@lru_cache(maxsize=None)
def _R2_generic() -> tuple[sp.Matrix, sp.Symbol, sp.Symbol]:
    """R_1^T dR_1/dt with the chain rule over angles a, b, c and their rates; linear in the rates, so its
    Jacobian in them is R_2 exactly (simplified once, on the 3 x 3 result)."""
    a, b, c = sp.symbols("a b c", real=True)
    rates = sp.symbols("a_d b_d c_d", real=True)
    R = R1(a, b, c)
    omega = vee(R.T * sum((R.diff(x) * xd for x, xd in zip((a, b, c), rates)), sp.zeros(3, 3)))
    return omega.jacobian(rates).applyfunc(sp.trigsimp), a, b


def R2(phi: sp.Expr, theta: sp.Expr) -> sp.Matrix:
    """(2): Euler rates to body angular velocity, Omega = R_2 Xi_dot.

    Derived from skew(Omega) = R_1^T dR_1/dt, dR_1/dt by the chain rule over the angles.
    """
    W, a, b = _R2_generic()
    return W.subs({a: phi, b: theta}, simultaneous=True)


def spherical_basis(alpha: sp.Expr, varphi: sp.Expr) -> sp.Matrix:
    """(5): R_S2C = [e_r, e_alpha, e_varphi], derived from the angles of (4).

    e_r points from buoy to UAV, e_alpha = d e_r / d alpha,
    e_varphi = (d e_r / d varphi) / cos(alpha); the triad is left-handed (Fig. 2).
    """
    e_r = sp.Matrix([sp.cos(alpha) * sp.cos(varphi), sp.cos(alpha) * sp.sin(varphi), sp.sin(alpha)])
    e_a = e_r.diff(alpha)
    e_p = sp.simplify(e_r.diff(varphi) / sp.cos(alpha))
    return sp.Matrix.hstack(e_r, e_a, e_p)
