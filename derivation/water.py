"""Water and air around the buoy (Section 2.4), from linear deep-water wave theory.

Each component n has the phase theta_n = -k_n (x cos psi_n + y sin psi_n) + omega_n t + sigma_n
of (11) and the velocity potential Phi_n = (A_n omega_n / k_n) e^{k_n z} cos(theta_n), which
satisfies Laplace's equation and the linear free-surface conditions with k_n = omega_n^2 / g.
The orbital velocity (12) is grad(Phi); the Stokes drift (15) is the phase average of
(xi . grad) u over the particle excursion xi; the slopes (13) follow from grad(zeta).
"""
from __future__ import annotations

from functools import lru_cache

import sympy as sp

from .symbols import U_1, A_w, P, omega_w, psi_1, psi_w, sigma_w, switch, t

g = P["g"]


def wave_number(n: int) -> sp.Expr:
    """Deep-water dispersion k_n = omega_n^2 / g (Section 2.4.1)."""
    return omega_w[n] ** 2 / g


def phase(n: int, x: sp.Expr, y: sp.Expr) -> sp.Expr:
    k = wave_number(n)
    return -k * (x * sp.cos(psi_w[n]) + y * sp.sin(psi_w[n])) + omega_w[n] * t + sigma_w[n]


def zeta(x: sp.Expr, y: sp.Expr, n_waves: int = len(A_w)) -> sp.Expr:
    """(11): water elevation."""
    return sum(A_w[n] * sp.sin(phase(n, x, y)) for n in range(n_waves))


_a, _om, _ps, _sg = sp.symbols("a om ps sg", positive=True)
_X, _Y, _Z, _TH = sp.symbols("X Y Z TH", real=True)


def _component(n: int) -> dict:
    return {_a: A_w[n], _om: omega_w[n], _ps: psi_w[n], _sg: sigma_w[n]}


@lru_cache(maxsize=None)
def _generic_velocity() -> sp.Matrix:
    """grad(Phi) of one generic component, Phi = (a om / k) e^{k z} cos(theta)."""
    k = _om ** 2 / g
    theta = -k * (_X * sp.cos(_ps) + _Y * sp.sin(_ps)) + _om * t + _sg
    phi = _a * _om / k * sp.exp(k * _Z) * sp.cos(theta)
    return sp.simplify(sp.Matrix([phi.diff(_X), phi.diff(_Y), phi.diff(_Z)]))


@lru_cache(maxsize=None)
def _generic_drift() -> sp.Matrix:
    """Phase average of (xi . grad) u for one component, xi the particle excursion."""
    k = _om ** 2 / g
    theta = -k * (_X * sp.cos(_ps) + _Y * sp.sin(_ps)) + _om * t + _sg
    u = _generic_velocity()
    xi = u.applyfunc(lambda c: sp.integrate(c, t))
    drift = u.jacobian([_X, _Y, _Z]) * xi
    drift = drift.subs(theta, _TH).subs({_X: 0, _Y: 0}).subs(_om * t + _sg, _TH)
    return drift.applyfunc(lambda c: sp.simplify(sp.integrate(sp.expand(c), (_TH, 0, 2 * sp.pi)) / (2 * sp.pi)))


def orbital_velocity(x: sp.Expr, y: sp.Expr, z: sp.Expr, n_waves: int = len(A_w)) -> sp.Matrix:
    """(12): U_w = grad(Phi), summed over the components."""
    v = _generic_velocity()
    return sum((v.subs({_X: x, _Y: y, _Z: z}).subs(_component(n)) for n in range(n_waves)), sp.zeros(3, 1))


def stokes_drift(z: sp.Expr, n_waves: int = len(A_w)) -> sp.Matrix:
    """(15): second-order mean drift of the water particles, summed over the components."""
    d = _generic_drift()
    return sum((d.subs(_Z, z).subs(_component(n)) for n in range(n_waves)), sp.zeros(3, 1))


def current(z: sp.Expr, n_waves: int = len(A_w)) -> sp.Matrix:
    """(14), (16): U_c = U_s + U_1 (horizontal)."""
    U1 = sp.Matrix([U_1 * sp.cos(psi_1), U_1 * sp.sin(psi_1), 0])
    return stokes_drift(z, n_waves) + U1


def stokes_drift_authors(n_waves: int = len(A_w)) -> sp.Matrix:
    """The Stokes drift as the authors' model adds it to the current (authors-code.md, "Scenarios as
    the authors ran them", C2): U_s = A^2 omega k e^(-0.1 k) per component along psi_w, in W, at a fixed
    depth: (15) at z = -0.05 m whatever the buoy's depth (``stokes_drift`` takes it at z_b)."""
    out = sp.zeros(3, 1)
    for n in range(n_waves):
        k = wave_number(n)
        U_s = A_w[n] ** 2 * omega_w[n] * k * sp.exp(-k / 10)
        out += sp.Matrix([U_s * sp.cos(psi_w[n]), U_s * sp.sin(psi_w[n]), 0])
    return out


def _by_switch(name: str, on: sp.Matrix, off: sp.Matrix) -> sp.Matrix:
    """Each entry ``switch(name, on_i, off_i)``: the switch at the top of the entry, so that its off
    branch is the former expression itself (the same arithmetic)."""
    return sp.Matrix([switch(name, a, b) for a, b in zip(on, off)])


def current_authors(n_waves: int = len(A_w)) -> sp.Matrix:
    """The current as the authors' model has it: U_1 plus ``stokes_drift_authors`` (in W, no depth)."""
    U1 = sp.Matrix([U_1 * sp.cos(psi_1), U_1 * sp.sin(psi_1), 0])
    return stokes_drift_authors(n_waves) + U1


def current_as_run(z: sp.Expr, n_waves: int = len(A_w)) -> sp.Matrix:
    """(14), (16) with the plant switch ``stokes_drift_authors``: the current U_1 plus the Stokes drift
    of (15) at z (off, ``current``), or plus the authors' fixed-depth drift (on, ``current_authors``)."""
    return _by_switch("stokes_drift_authors", current_authors(n_waves), current(z, n_waves))


def water_velocity(x: sp.Expr, y: sp.Expr, z: sp.Expr, n_waves: int = len(A_w)) -> sp.Matrix:
    """(12) + (14): orbital velocity plus current at a point, the current as in ``current_as_run``."""
    orb = orbital_velocity(x, y, z, n_waves)
    return _by_switch("stokes_drift_authors", orb + current_authors(n_waves), orb + current(z, n_waves))


def surface_normal(x: sp.Expr, y: sp.Expr, n_waves: int = len(A_w)) -> sp.Matrix:
    """Upward normal (not unit) of the surface z = zeta(x, y, t)."""
    X, Y = sp.symbols("X Y", real=True)
    zt = zeta(X, Y, n_waves)
    return sp.Matrix([-zt.diff(X), -zt.diff(Y), 1]).subs({X: x, Y: y})


def tangent_angles(x: sp.Expr, y: sp.Expr, psi: sp.Expr, n_waves: int = len(A_w)) -> tuple[sp.Expr, sp.Expr]:
    """Roll and pitch that put the body z-axis of R_1(phi, theta, psi) on the surface normal.

    Assumption 2 / (67). With R_1 = R_z(psi) R_x(phi) R_y(theta) of (1), the third column
    of R_1 is R_z(psi) [sin(th), -sin(ph) cos(th), cos(ph) cos(th)], so with the (not unit)
    normal n and n' = R_z(psi)^T n (n'_z = 1 > 0):
    tan(phi) = -n'_y / n'_z and sin(theta) = n'_x / |n|, i.e.
    tan(theta) = n'_x / sqrt(n'_y^2 + n'_z^2) = cos(phi) n'_x / n'_z.

    (Before issue 16 this took sin(phi) = -n'_y / |n|, which is sin(phi) cos(theta): the
    z-axis was off the normal by a second-order angle, 0.008-0.03 deg at slopes 0.06-0.17.)
    """
    n = surface_normal(x, y, n_waves)
    nb = sp.Matrix([[sp.cos(psi), sp.sin(psi), 0], [-sp.sin(psi), sp.cos(psi), 0], [0, 0, 1]]) * n
    phi = sp.atan(-nb[1] / nb[2])
    theta = sp.atan(nb[0] / sp.sqrt(nb[1] ** 2 + nb[2] ** 2))
    return phi, theta


AUTHORS_TILT_MAX = sp.Rational(15, 100)     # rad, their saturation of the buoy's roll and pitch


def authors_angles(x: sp.Expr, y: sp.Expr, n_waves: int = len(A_w)) -> tuple[sp.Expr, sp.Expr]:
    """The buoy's roll and pitch as the authors' model sets them (authors-code.md, "Buoy attitude, as
    coded"), in place of (67): the water's world-frame slopes, phi_b = atan(dzeta/dy) =
    atan(sum -A k sin(psi_w) cos f), theta_b = atan(dzeta/dx) = atan(sum -A k cos(psi_w) cos f), f the
    phase of (11), each saturated to +-0.15 rad and not rotated to the buoy's heading; R_b is then
    R_1(phi_b, theta_b, psi_b) of (1) (their ZXY body-to-earth block). With these signs the body z-axis
    leans *against* the surface normal in x (theta_b has the sign of dzeta/dx, the normal's x component
    is -dzeta/dx), as their C2 force balance confirms."""
    n = surface_normal(x, y, n_waves)
    sat = lambda a: sp.Min(sp.Max(a, -AUTHORS_TILT_MAX), AUTHORS_TILT_MAX)  # noqa: E731
    return sat(sp.atan(-n[1])), sat(sp.atan(-n[0]))
