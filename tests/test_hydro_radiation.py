"""The radiation state-space fits (``tethered_uav.hydro.radiation``) of the committed tables: B(ω) within
the stated error, stable, passive; the impulse response against the inverse transform of B(ω)."""
from __future__ import annotations

import numpy as np
import pytest

from tethered_uav.hydro import radiation, tables


@pytest.mark.parametrize("system", tables.SYSTEMS)
def test_committed_fits_are_stable_passive_and_within_the_stated_error(system):
    t = tables.load(system)
    for i, fit in radiation.fits(t).items():
        B = t["B"][:, i, i]
        assert np.max(np.abs(fit.damping(t["omega"]) - B)) <= radiation.TOLERANCE * np.max(B), (system, i)
        assert np.all(np.linalg.eigvals(fit.A).real < 0), (system, i)
        assert fit.passive(), (system, i)


def test_heave_impulse_response_against_the_inverse_transform_of_b():
    """K(t) = (2/π)∫B cos ωt dω of the table against C e^{At} B over the first 5 s, within 5 % of K(0):
    the table stops at 15 rad/s, where B33 is still 9 % of its peak, which bounds the agreement (surge, sway
    and yaw radiate mostly above the table's range, so their kernels are not determined by it)."""
    t = tables.load("table1")
    fit = radiation.fits(t)[2]
    times = np.linspace(0.0, 5.0, 501)
    K = radiation.impulse_from_damping(t["omega"], t["B"][:, 2, 2], times)
    assert np.max(np.abs(fit.impulse(times) - K)) < 0.05 * K[0]


@pytest.mark.parametrize("mode", radiation.MODES)
def test_impulse_response_is_the_transform_of_its_own_damping(mode):
    """The state-space time response C e^{At} B against the cosine transform of its own Re K̂(jω) over a
    band wide enough to hold it (the time and frequency forms of one system agree)."""
    fit = radiation.fits(tables.load("table1"))[mode]
    w = np.linspace(1e-4, 400 * np.max(np.abs(fit.poles)), 400_001)
    times = np.linspace(0.05, 3.0, 60)
    K = radiation.impulse_from_damping(w, fit.damping(w), times)
    ref = fit.impulse(times)
    assert np.max(np.abs(ref - K)) < 0.01 * np.max(np.abs(ref))


def test_checks_can_fail():
    """An unstable pole and a negative damping band are found."""
    A = np.array([[0.0, 1.0], [-4.0, -1.0]])
    ok = radiation.Fit(2, A, np.array([[0.0], [1.0]]), np.array([[0.0, 1.0]]), 0.0)   # s/(s²+s+4): passive
    assert ok.stable() and ok.passive()
    assert not radiation.Fit(2, -A, ok.B, ok.C, 0.0).stable()
    assert not radiation.Fit(2, A, ok.B, np.array([[3.0, 1.0]]), 0.0).passive()      # (s+3)/(...): B̂ < 0 above √6


@pytest.mark.slow
def test_refit_reproduces_the_committed_order():
    """fit_mode on the table gives the committed fit's order and an error within the tolerance."""
    t = tables.load("table1")
    for i, committed in radiation.fits(t).items():
        fit = radiation.fit_mode(t, i)
        assert fit.order == committed.order and fit.error <= radiation.TOLERANCE


@pytest.mark.parametrize("system", ["table1", "S1"])
def test_free_heave_decay_against_the_bem_prediction(system):
    """Cummins' heave equation (m_b + A33(∞)) z̈ + C x_r + C33 z = 0, ẋ_r = A x_r + B ż with the fitted memory,
    released from 1 cm: its period and damping ratio (over the 2nd to 5th peaks, once the memory's own
    transients have died out) within 5 % of those predicted from A33(ω), B33(ω) and C33 (the same decay through
    the plant: test_hydro_plant.py)."""
    t = tables.load(system)
    fit, n = radiation.fits(t)[2], radiation.fits(t)[2].order
    m, c33 = float(t["mass"] + t["A_inf"][2, 2]), float(t["stiffness"][2, 2])
    M = np.zeros((n + 2, n + 2))
    M[0, 1] = 1.0
    M[1, 0], M[1, 2:] = -c33 / m, -fit.C.ravel() / m
    M[2:, 1], M[2:, 2:] = fit.B.ravel(), fit.A
    lam, V = np.linalg.eig(M)
    times = np.arange(0.0, 6.0, 1e-3)
    x0 = np.zeros(n + 2)
    x0[0] = 0.01
    z = np.real((V[0] * np.linalg.solve(V, x0)) @ np.exp(np.outer(lam, times)))
    peaks = np.flatnonzero((z[1:-1] > z[:-2]) & (z[1:-1] >= z[2:]) & (z[1:-1] > 0)) + 1
    use = peaks[1:5]
    period = float(np.mean(np.diff(times[use])))
    sigma = -np.polyfit(times[use], np.log(z[use]), 1)[0]
    zeta = sigma / np.hypot(sigma, 2 * np.pi / period)
    p = tables.heave_pole(t)
    assert period == pytest.approx(2 * np.pi / p.imag, rel=0.05)
    assert zeta == pytest.approx(-p.real / abs(p), rel=0.05)
