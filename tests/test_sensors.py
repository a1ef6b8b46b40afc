"""Tests for tethered_uav.sensors (paper Section 4.1) and the generated (9)-(10)."""
import math
from functools import lru_cache

import casadi as ca
import numpy as np
import pytest

from tethered_uav.control.sensors import (
    COLUMNS,
    PAPER_MAV,
    SIGNALS,
    SensorSpec,
    draw,
    draw_components,
    mean_abs_biased_normal,
    noise_std_for_mav,
)
from tethered_uav.model.generated import generated_dir

DEG = math.pi / 180.0
N = 200_000


def test_paper_mav_values():
    spec = SensorSpec()
    expected = {"phi_u": 0.5 * DEG, "theta_u": 0.5 * DEG, "psi_u": 0.5 * DEG,
                "x_u": 0.02, "y_u": 0.02, "z_u": 0.02, "psi_b": 5.0 * DEG,
                "alpha": 0.16 * DEG, "varphi": 0.16 * DEG, "r": 0.02}
    assert set(expected) == set(SIGNALS) and len(SIGNALS) == 10
    for name, m in expected.items():
        assert spec.mav_of(name) == pytest.approx(m, rel=1e-15)
    assert spec.sample_rate_hz == 50.0 and spec.dt == pytest.approx(0.02)
    assert len(PAPER_MAV) == len(SIGNALS)


@pytest.mark.parametrize("b", [0.0, 0.3, 0.5, 0.8, 0.95])
def test_folded_normal_formula_vs_quadrature(b):
    s = 0.7
    x = np.linspace(-12 * s, 12 * s, 400_001)
    pdf = np.exp(-x**2 / (2 * s * s)) / (s * math.sqrt(2 * math.pi))
    quad = np.trapezoid(np.abs(b + x) * pdf, x)
    assert mean_abs_biased_normal(b, s) == pytest.approx(quad, rel=1e-8)
    assert mean_abs_biased_normal(-b, s) == pytest.approx(quad, rel=1e-8)


@pytest.mark.parametrize("f", [0.0, 0.25, 0.5, 0.9])
def test_noise_std_solves_mav(f):
    mav = 0.02
    s = noise_std_for_mav(mav, f * mav)
    assert mean_abs_biased_normal(f * mav, s) == pytest.approx(mav, rel=1e-12)
    if f == 0.0:
        assert s == pytest.approx(mav * math.sqrt(math.pi / 2), rel=1e-15)


@pytest.mark.parametrize("f", [0.0, 0.5, 0.9])
def test_empirical_mav_per_signal(f):
    spec = SensorSpec(bias_fraction=f)
    e = draw(spec, N, seed=1234)
    assert e.shape == (N, len(COLUMNS)) and not e[:, len(SIGNALS):].any()      # no rate errors in this model
    emp = np.mean(np.abs(e), axis=0)
    for k, name in enumerate(SIGNALS):
        assert emp[k] == pytest.approx(spec.mav[k], rel=0.02), name


def test_bias_constant_within_seed():
    spec = SensorSpec(bias_fraction=0.5)
    e = draw(spec, N, seed=7)
    bias, noise = draw_components(spec, N, seed=7)
    np.testing.assert_array_equal(e[:, :len(SIGNALS)], noise + bias)
    np.testing.assert_allclose(np.abs(bias), 0.5 * np.asarray(spec.mav), rtol=1e-15)
    # the sample mean recovers the same signed bias in both halves of the run
    tol = 5 * spec.noise_std / math.sqrt(N // 2)
    for half in (e[: N // 2, :len(SIGNALS)], e[N // 2:, :len(SIGNALS)]):
        assert np.all(np.abs(half.mean(axis=0) - bias) < tol)
    # the bias does not depend on the run length; shorter runs are prefixes
    bias_short, _ = draw_components(spec, 10, seed=7)
    np.testing.assert_array_equal(bias_short, bias)
    np.testing.assert_array_equal(draw(spec, 100, seed=7), e[:100])


def test_bias_differs_between_seeds():
    spec = SensorSpec(bias_fraction=0.5)
    biases = np.array([draw_components(spec, 1, seed=s)[0] for s in range(20)])
    assert not np.array_equal(biases[0], biases[1])
    assert len({tuple(np.sign(b)) for b in biases}) > 10
    # empirical means of full runs also differ in sign for some signal
    m0 = draw(spec, N, seed=0).mean(axis=0)
    m1 = draw(spec, N, seed=1).mean(axis=0)
    assert np.any(np.sign(m0) != np.sign(m1))


def test_same_seed_identical_and_different_seed_differs():
    spec = SensorSpec()
    np.testing.assert_array_equal(draw(spec, 1000, 42), draw(spec, 1000, 42))
    assert not np.allclose(draw(spec, 1000, 42), draw(spec, 1000, 43))


def test_disabled_gives_zeros():
    spec = SensorSpec(enabled=False)
    e = draw(spec, 500, seed=3)
    assert e.shape == (500, len(COLUMNS))
    assert np.all(e == 0.0)


def test_invalid_spec():
    with pytest.raises(ValueError):
        SensorSpec(bias_fraction=1.0)
    with pytest.raises(ValueError):
        SensorSpec(mav=(0.1,) * 3)


def _e_r(alpha, varphi):
    return np.array([np.cos(alpha) * np.cos(varphi), np.cos(alpha) * np.sin(varphi),
                     np.sin(alpha)])


@lru_cache(maxsize=None)
def _generated_buoy_from_uav() -> ca.Function:
    return ca.Function.load(str(generated_dir() / "buoy_from_uav.casadi"))


def buoy_from_uav(r_u, v_u, r, alpha, varphi, r_d, alpha_d, varphi_d):
    """The generated (9)-(10) as numpy."""
    r_b, v_b = _generated_buoy_from_uav()(r_u, v_u, [r, alpha, varphi], [r_d, alpha_d, varphi_d])
    return np.asarray(r_b).ravel(), np.asarray(v_b).ravel()


def test_position_inverts_eq9():
    rng = np.random.default_rng(0)
    for _ in range(200):
        r_b = rng.uniform(-50, 50, 3)
        r = rng.uniform(0.5, 30)
        alpha = rng.uniform(-math.pi / 2, math.pi / 2)
        varphi = rng.uniform(-math.pi, math.pi)
        # (9) with R_S2C from (5) and spherical vector [r, 0, 0], typed here as the check
        ca_, sa, cp, sp = np.cos(alpha), np.sin(alpha), np.cos(varphi), np.sin(varphi)
        R = np.array([[ca_ * cp, -sa * cp, -sp], [ca_ * sp, -sa * sp, cp], [sa, ca_, 0.0]])
        r_u = r_b + R @ np.array([r, 0.0, 0.0])
        out, _ = buoy_from_uav(r_u, np.zeros(3), r, alpha, varphi, 0.0, 0.0, 0.0)
        np.testing.assert_allclose(out, r_b, rtol=0, atol=1e-12)


# smooth analytic trajectory
def _traj(t):
    r = 20.0 + 0.5 * np.sin(0.7 * t)
    r_d = 0.35 * np.cos(0.7 * t)
    alpha = 0.8 + 0.2 * np.sin(1.1 * t)
    alpha_d = 0.22 * np.cos(1.1 * t)
    varphi = 0.3 * t + 0.1 * np.cos(t)
    varphi_d = 0.3 - 0.1 * np.sin(t)
    r_u = np.array([3.0 * t, np.sin(t), 5.0 + 0.1 * t**2])
    v_u = np.array([3.0, np.cos(t), 0.2 * t])
    return r_u, v_u, r, alpha, varphi, r_d, alpha_d, varphi_d


def test_velocity_eq10_matches_finite_difference_of_eq9():
    h = 1e-5
    for t in np.linspace(0.0, 10.0, 41):
        _, v_b = buoy_from_uav(*_traj(t))
        rp, _ = buoy_from_uav(*_traj(t + h))
        rm, _ = buoy_from_uav(*_traj(t - h))
        fd = (rp - rm) / (2 * h)
        np.testing.assert_allclose(v_b, fd, rtol=0, atol=1e-6)
    # and it is not trivially v_u: the tether term matters
    r_u, v_u, *_ = _traj(1.0)
    _, v_b = buoy_from_uav(*_traj(1.0))
    assert np.linalg.norm(v_b - v_u) > 1.0
