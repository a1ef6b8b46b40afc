"""Cummins' radiation memory as a small state-space model, fitted to a BEM table (numpy; the fit's
constrained numerator step uses scipy, of the ``[hydro]`` and dev extras; reading a fit needs numpy only).

The radiation force of mode i is −A_ii(∞) ẍ_i − ∫ K_ii(t − τ) ẋ_i(τ) dτ, with the kernel's transfer
function K(jω) = B(ω) + jω (A(ω) − A(∞)) (Ogilvie's relations) and K(t) = (2/π) ∫ B(ω) cos ωt dω. The fit
K̂(s) = P(s)/Q(s) has a zero at s = 0 (K(0) = 0) and relative degree 1 (K(0⁺) finite), is made by
Sanathanan–Koerner iterations of a linear least-squares fit of K(jω) over the table's range, its
unstable poles reflected, and its order raised until B̂(ω) is within ``TOLERANCE`` of B(ω). The fitted
system is checked stable (every pole in the left half-plane) and passive (B̂(ω) ≥ 0 at every frequency,
to ``PASSIVE_SLACK``).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.radiation_memory import MODES  # surge, sway, heave, yaw: the buoy's integrated modes

TOLERANCE = 0.02      # the stated error: max |B̂(ω) − B(ω)| over the table ≤ 2 % of max B(ω)
MAX_ORDER = 12
PASSIVE_SLACK = 1e-6  # B̂(ω) ≥ −10⁻⁶ max B̂: the constrained fit's numerical floor, far below the BEM's precision
ITERATIONS = 30


@dataclass(frozen=True)
class Fit:
    """ẋ_r = A x_r + B ẋ (the mode's velocity), F_r = −C x_r: the memory part of the radiation force."""
    mode: int
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    error: float            # max |B̂ − B| / max B over the table

    @property
    def order(self) -> int:
        return self.A.shape[0]

    @property
    def poles(self) -> np.ndarray:
        return np.linalg.eigvals(self.A)

    def response(self, omega: np.ndarray) -> np.ndarray:
        """K̂(jω) = C (jωI − A)⁻¹ B = Σ_k r_k / (jω − λ_k), r_k the residues at the poles λ_k."""
        lam, r = self._modal()
        return (r[None, :] / (1j * np.asarray(omega)[:, None] - lam[None, :])).sum(axis=1)

    def _modal(self) -> tuple[np.ndarray, np.ndarray]:
        """The poles λ_k and residues r_k = (C V)_k (V⁻¹ B)_k of the eigen-decomposition A = V Λ V⁻¹."""
        lam, V = np.linalg.eig(self.A)
        return lam, (self.C @ V).ravel() * np.linalg.solve(V, self.B).ravel()

    def damping(self, omega: np.ndarray) -> np.ndarray:
        """B̂(ω) = Re K̂(jω)."""
        return self.response(omega).real

    def impulse(self, t: np.ndarray) -> np.ndarray:
        """K̂(t) = C e^{At} B = Σ_k r_k e^{λ_k t}."""
        lam, r = self._modal()
        return np.real(np.exp(np.outer(t, lam)) @ r)

    def stable(self) -> bool:
        return bool(np.all(self.poles.real < 0))

    def passive(self) -> bool:
        """B̂(ω) ≥ 0 at every ω (the radiation memory takes energy out of the body, never in), to
        ``PASSIVE_SLACK`` of its peak, on a dense logarithmic grid from 10⁻⁴ to 10⁵ times the largest
        pole's modulus (B̂ ∝ ω² below it and ∝ ω⁻² above)."""
        b = self.damping(passivity_grid(self.poles, 20000))
        return bool(np.min(b) >= -PASSIVE_SLACK * np.max(b))


def passivity_grid(poles: np.ndarray, n: int) -> np.ndarray:
    """n frequencies from 10⁻⁴ to 10⁵ times the largest pole's modulus, logarithmically spaced."""
    return np.geomspace(1e-4, 1e5, n) * np.max(np.abs(poles))


def kernel(t: dict[str, np.ndarray], i: int) -> np.ndarray:
    """K(jω) = B_ii(ω) + jω (A_ii(ω) − A_ii(∞)) of a hydro table."""
    return t["B"][:, i, i] + 1j * t["omega"] * (t["A"][:, i, i] - t["A_inf"][i, i])


def impulse_from_damping(omega: np.ndarray, B: np.ndarray, times: np.ndarray) -> np.ndarray:
    """K(t) = (2/π) ∫ B(ω) cos ωt dω by the trapezoidal rule over [0, ω_max], B(0) = 0 (truncated there)."""
    w, b = np.concatenate([[0.0], omega]), np.concatenate([[0.0], B])
    return 2 / np.pi * np.trapezoid(b * np.cos(np.outer(times, w)), w, axis=1)


def _companion(num: np.ndarray, den: np.ndarray, scale: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A controllable-canonical realization in s of num(s')/den(s'), s' = s/scale (num ascending, den
    descending and monic): (s'I − A')⁻¹ = scale (sI − scale A')⁻¹."""
    n = den.size - 1
    A = np.zeros((n, n))
    A[:-1, 1:] = np.eye(n - 1)
    A[-1, :] = -den[::-1][:-1]
    B = np.zeros((n, 1))
    B[-1, 0] = 1.0
    C = np.zeros((1, n))
    C[0, :num.size] = num
    return A * scale, B, C * scale


def _basis(jw: np.ndarray, den: np.ndarray, n: int) -> np.ndarray:
    """The columns s'^k / Q(s'), k = 1..n-1: K̂ is linear in the numerator for a fixed denominator."""
    return np.stack([jw ** k for k in range(1, n)], axis=1) / np.polyval(den, jw)[:, None]


def _numerator(jw: np.ndarray, K: np.ndarray, den: np.ndarray, n: int, grid: np.ndarray) -> np.ndarray:
    """The least-squares numerator s'(c_1 + ... + c_{n-1} s'^{n-2}) (ascending) for a fixed denominator,
    constrained to Re K̂(jω) ≥ 0 on ``grid`` (scaled frequencies): a small quadratic programme."""
    from scipy.optimize import minimize
    cols = _basis(jw, den, n)
    M, y = np.vstack([cols.real, cols.imag]), np.concatenate([K.real, K.imag])
    G = _basis(1j * grid, den, n).real
    free, *_ = np.linalg.lstsq(M, y, rcond=None)
    if np.all(G @ free >= 0):
        return np.concatenate([[0.0], free])
    H, f = M.T @ M, M.T @ y
    res = minimize(lambda c: 0.5 * c @ H @ c - f @ c, free, jac=lambda c: H @ c - f, method="SLSQP",
                   constraints=[{"type": "ineq", "fun": lambda c: G @ c, "jac": lambda c: G}],
                   options={"maxiter": 500, "ftol": 1e-12})
    return np.concatenate([[0.0], res.x])


def fit_order(omega: np.ndarray, K: np.ndarray, n: int, mode: int) -> Fit:
    """The order-n fit of K(jω) (Sanathanan–Koerner), unstable poles reflected, numerator refitted."""
    scale = float(omega[np.argmax(np.abs(K.real))])
    jw = 1j * omega / scale
    den = np.zeros(n + 1)                      # descending, monic
    den[0] = 1.0
    weight = np.ones_like(omega)
    for _ in range(ITERATIONS):
        # P(jw) − K Q(jw) = K (jw)^n, unknowns: numerator c_1..c_{n-1}, denominator a_0..a_{n-1}
        cols = [jw ** k for k in range(1, n)] + [-K * jw ** k for k in range(n)]
        M = np.stack(cols, axis=1) / weight[:, None]
        rhs = K * jw ** n / weight
        sol, *_ = np.linalg.lstsq(np.vstack([M.real, M.imag]), np.concatenate([rhs.real, rhs.imag]), rcond=None)
        den = np.concatenate([[1.0], sol[n - 1:][::-1]])
        weight = np.abs(np.polyval(den, jw))
    roots = np.roots(den)
    roots = np.where(roots.real > 0, -roots.real + 1j * roots.imag, roots)     # reflect into the left half-plane
    den = np.real(np.poly(roots))
    num = _numerator(jw, K, den, n, passivity_grid(roots, 3000))
    A, B, C = _companion(num, den, scale)
    fit = Fit(mode, A, B, C, 0.0)
    err = np.max(np.abs(fit.damping(omega) - K.real)) / np.max(K.real)
    return Fit(mode, A, B, C, float(err))


def fit_mode(t: dict[str, np.ndarray], i: int, tolerance: float = TOLERANCE) -> Fit:
    """The lowest order whose fit is stable, passive and within ``tolerance`` on B_ii(ω)."""
    omega, K = t["omega"], kernel(t, i)
    best = None
    for n in range(2, MAX_ORDER + 1):
        fit = fit_order(omega, K, n, i)
        if fit.stable() and fit.passive():
            if fit.error <= tolerance:
                return fit
            best = fit if best is None or fit.error < best.error else best
    raise ValueError(f"radiation fit of mode {i + 1}: no stable, passive fit of order <= {MAX_ORDER} within "
                     f"{tolerance:.0%} of B(ω) (best {best.error:.1%})" if best else "no stable, passive fit")


def fit_arrays(t: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The fits of the plant's modes as arrays for a hydro table: fit{i}_A, _B, _C (i the mode's index)."""
    out = {}
    for i in MODES:
        fit = fit_mode(t, i)
        out |= {f"fit{i}_A": fit.A, f"fit{i}_B": fit.B, f"fit{i}_C": fit.C}
    return out


def fits(t: dict[str, np.ndarray]) -> dict[int, Fit]:
    """The fits stored in a hydro table, by mode index, their error on B(ω) recomputed."""
    out = {}
    for i in MODES:
        fit = Fit(i, t[f"fit{i}_A"], t[f"fit{i}_B"], t[f"fit{i}_C"], 0.0)
        B = t["B"][:, i, i]
        out[i] = Fit(i, fit.A, fit.B, fit.C, float(np.max(np.abs(fit.damping(t["omega"]) - B)) / np.max(B)))
    return out
