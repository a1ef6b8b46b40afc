"""The buoy-heading estimate of the DSVCS (control.dsvcs.heading_filter) against what it is built to do:
exact on its own model, the running mean at first, the low-pass's noise variance after, wrap-safe."""
from __future__ import annotations

import numpy as np

from tethered_uav.control.dsvcs import heading_filter

DT, TAU_YAW, TAU_PSI = 0.02, 0.15, 20.0


def _run(psi_b: np.ndarray, varphi: np.ndarray, tau_yaw: float = TAU_YAW, tau_psi: float = TAU_PSI) -> np.ndarray:
    f, s, out = heading_filter(DT, tau_yaw, tau_psi), np.zeros(3), []
    for p, v in zip(psi_b, varphi):
        est, s = f(s, p, v)
        out.append(float(est))
    return np.array(out)


def _lag(varphi: np.ndarray, tau: float) -> np.ndarray:
    """A first-order lag, discretised as the filter's model, started on its input."""
    y = np.empty_like(varphi)
    y[0] = varphi[0]
    for k in range(1, len(varphi)):
        y[k] = y[k - 1] + DT / (tau + DT) * (varphi[k] - y[k - 1])
    return y


def test_a_buoy_that_follows_its_pull_with_the_modelled_lag_is_tracked_exactly():
    """A turn at 0.2 rad/s after 5 s straight, the heading lagging the azimuth by tau_yaw, 3 deg off
    it: no error at any sample (a plain 5 s low-pass of psi_b - varphi is about 0.2 * 0.15 rad off as
    the turn starts)."""
    t = np.arange(3000) * DT
    varphi = 0.2 * np.clip(t - 5.0, 0.0, None)
    psi_b = _lag(varphi, TAU_YAW) + np.radians(3.0)
    assert np.max(np.abs(_run(psi_b, varphi) - psi_b)) < 1e-9
    plain = _run(psi_b, varphi, tau_yaw=0.0, tau_psi=5.0)
    assert np.max(np.abs(plain - psi_b)[t > 5]) > 0.02          # after the turn starts


def test_the_first_samples_are_averaged_then_low_passed_with_the_first_order_variance():
    """Fixed azimuth, white heading noise of 5 deg: while fewer than tau_psi / dt samples, the estimate
    is their running mean; long after, its error variance is sigma^2 g / (2 - g), g = dt / (tau_psi + dt)
    (tau_psi = 2 s here, so that 60 000 samples hold 600 of the filter's memory lengths)."""
    rng = np.random.default_rng(7)
    sigma, n, tau = np.radians(5.0), 60000, 2.0
    varphi = np.full(n, 0.4)
    noise = rng.normal(0.0, sigma, n)
    est = _run(varphi + 0.05 + noise, varphi, tau_psi=tau) - varphi
    k = np.arange(1, 101)
    assert np.allclose(est[:100], 0.05 + np.cumsum(noise[:100]) / k, atol=1e-12)
    assert not np.isclose(est[200], 0.05 + np.mean(noise[:201]), atol=1e-6)   # no longer the mean
    g = DT / (tau + DT)
    tail = est[1000:] - 0.05
    assert abs(np.var(tail) / (sigma ** 2 * g / (2 - g)) - 1) < 0.15
    assert abs(np.mean(tail)) < 0.1 * sigma


def test_headings_across_plus_minus_pi_are_averaged_on_the_circle():
    """Heading and azimuth on either side of +-pi: the estimate is the true heading modulo 2 pi."""
    rng = np.random.default_rng(3)
    varphi = np.full(2000, -np.pi + 0.01)
    truth = np.pi - 0.02
    psi_b = (truth + rng.normal(0.0, np.radians(2.0), 2000) + np.pi) % (2 * np.pi) - np.pi
    err = (_run(psi_b, varphi) - truth + np.pi) % (2 * np.pi) - np.pi
    assert np.max(np.abs(err[500:])) < np.radians(0.5)
