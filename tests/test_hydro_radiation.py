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
    the table stops at 15 rad/s, where B33 is still 8 % of its peak, which bounds the agreement (surge, sway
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
