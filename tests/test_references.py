"""Tests for tethered_uav.references (filters and the C1 setpoint schedule)."""
from math import factorial
from pathlib import Path

import numpy as np
import pytest

from tethered_uav.control.references import (
    ALPHA_BAR_MAX,
    C1Schedule,
    LowPass,
    Schedule,
    alpha_bar,
)

REF = Path("/work/shared/reference/C1.csv")


def crit_step(n, w, t):
    wt = w * t
    return 1.0 - np.exp(-wt) * sum(wt**k / factorial(k) for k in range(n))


def run_step(f, N, u=1.0):
    f.reset(0.0)
    out = np.array([f.step(u) for _ in range(N)])
    return out[:, 0], out[:, 1], out[:, 2]


@pytest.mark.parametrize("order", [1, 2, 3, 4])
def test_unit_dc_gain(order):
    f = LowPass(order, 2.0, None, dt=0.01)
    f.reset(0.0)
    for _ in range(4000):
        y, yd, ydd = f.step(3.7)
    assert y == pytest.approx(3.7, abs=1e-9)
    assert abs(yd) < 1e-9 and abs(ydd) < 1e-9
    # DC gain of the discrete model: C (I - Ad)^-1 Bd = 1
    g = np.linalg.solve(np.eye(order) - f.Ad, f.Bd)[0]
    assert g == pytest.approx(1.0, abs=1e-12)
    g2 = LowPass(order, 1.3, 0.7, dt=0.01)
    assert np.linalg.solve(np.eye(order) - g2.Ad, g2.Bd)[0] == pytest.approx(1.0, abs=1e-12)


@pytest.mark.parametrize("order,w", [(1, 2.0), (2, 1 / 3), (3, 1 / 3), (4, 2.0), (3, 0.125)])
def test_step_response_matches_analytic(order, w):
    dt = 0.02
    N = int(round(8 * order / w / dt))
    y, _, _ = run_step(LowPass(order, w, None, dt), N)
    t = dt * np.arange(1, N + 1)
    err = np.max(np.abs(y - crit_step(order, w, t)))
    assert err < 1e-10  # ZOH-exact: much better than O(dt)


def test_step_response_underdamped_second_order():
    w, z, dt = 1.5, 0.4, 0.01
    y, _, _ = run_step(LowPass(2, w, z, dt), 2000)
    t = dt * np.arange(1, 2001)
    wd = w * np.sqrt(1 - z * z)
    ya = 1 - np.exp(-z * w * t) * (np.cos(wd * t) + z / np.sqrt(1 - z * z) * np.sin(wd * t))
    assert np.max(np.abs(y - ya)) < 1e-10


def test_butterworth_and_cascade_forms():
    f = LowPass.butterworth(4, 2.0, 0.01)
    tt = np.array([0.5, 1.0, 3.0])
    idx = np.round(tt / 0.01).astype(int) - 1
    y, _, _ = run_step(f, 400)
    assert np.allclose(y[idx], f.step_response(tt), atol=1e-10)
    g = LowPass(4, 2.0, 1.0, 0.01)  # (s^2+2ws+w^2)^2 == (s+w)^4
    assert np.allclose(g.den, LowPass(4, 2.0, None, 0.01).den)


@pytest.mark.parametrize("order,zeta", [(2, None), (2, 0.6), (3, None), (4, None), (4, 0.8)])
def test_derivatives_match_finite_differences(order, zeta):
    dt = 0.001
    f = LowPass(order, 2.0, zeta, dt)
    f.reset(1.0)
    u = lambda k: 1.0 + 2.0 * (k * dt >= 0.3) - 1.5 * (k * dt >= 2.0)
    out = np.array([f.step(u(k)) for k in range(4000)])
    y, yd, ydd = out.T
    fd1 = (y[2:] - y[:-2]) / (2 * dt)
    fd2 = (yd[2:] - yd[:-2]) / (2 * dt)
    scale1, scale2 = np.abs(yd).max(), np.abs(ydd).max()
    # away from the input jumps (for order 2, y'' jumps with the input)
    k = np.arange(1, 3999)
    mask = (np.abs(k * dt - 0.3) > 3 * dt) & (np.abs(k * dt - 2.0) > 3 * dt)
    assert np.max(np.abs(fd1 - yd[1:-1])[mask]) < 1e-4 * scale1
    assert np.max(np.abs(fd2 - ydd[1:-1])[mask]) < 1e-3 * scale2


def test_raw_schedule():
    s = C1Schedule()
    r = s.raw(0.0)
    assert (r["u_b0"], r["r_0"], r["varphi_0"], r["velocity_mode"]) == (0.0, 3.5, 0.0, 0)
    assert s.raw(5.0)["r_0"] == 6.7 and s.raw(5.0)["z_u0"] == pytest.approx(5.012, abs=1e-3)
    r = s.raw(10.0)
    assert (r["u_b0"], r["r_0"], r["velocity_mode"], r["u_b0_filter_input"]) == (5.0, 7.0, 1, 0.0)
    assert s.raw(12.5)["u_b0_filter_input"] == 5.0
    assert s.raw(40.0)["varphi_0"] == pytest.approx(2 * np.pi)


def test_alpha_bar_eq46_and_its_bound():
    f = alpha_bar()
    assert float(f([0.0625 + 7 * np.sin(np.pi / 4), 0.0625, 7.0], 0, 0)[0]) == pytest.approx(np.pi / 4, abs=1e-15)
    assert float(f([0.0625 + 7.5, 0.0625, 7.0], 0, 0)[0]) == ALPHA_BAR_MAX      # above the UAV's reach: the bound


@pytest.fixture(scope="module")
def c1():
    if not REF.exists():
        pytest.skip("reference run not available")
    d = np.genfromtxt(REF, delimiter=",", names=True)
    return d, C1Schedule().run(d["t"], z_b=d["z_b"] - 10.0)


def rms(e):
    return float(np.sqrt(np.mean(np.asarray(e) ** 2)))


def test_c1_u_b_ref(c1):
    d, o = c1
    assert rms(o["u_b_ref"] - d["u_b_ref"]) < 1e-4       # achieved 3.5e-6 m/s
    assert np.array_equal(o["u_b0"], d["u_b_setpoint"])


def test_c1_r_ref(c1):
    d, o = c1
    assert rms(o["r_ref"] - d["r_ref"]) < 1e-3           # achieved 2.0e-4 m (max 1.6e-3 at t~1.5 s)


def test_c1_z_u_ref(c1):
    d, o = c1
    assert rms(o["z_u_ref"] - (d["z_u_ref"] - 10.0)) < 1e-3   # achieved 4.8e-5 m


def test_c1_varphi_ref(c1):
    d, o = c1
    assert rms(o["varphi_ref_deg"] - d["varphi_ref_deg"]) < 0.01   # achieved 8.5e-4 deg
    assert np.allclose(o["psi_u_ref"], o["varphi_ref"])            # eq. (47)


def test_c1_velocity_mode_switch(c1):
    d, o = c1
    t = d["t"]
    t_ref = t[np.argmax(d["velocity_mode"] > 0.5)]
    t_mine = t[np.argmax(o["velocity_mode"] > 0)]
    assert abs(t_ref - t_mine) <= 0.05
    assert np.array_equal(o["velocity_mode"], d["velocity_mode"].astype(int))


def test_c1_alpha_ref_eq46(c1):
    d, o = c1
    # their alpha_ref uses their (noisy/measured) z_b: looser check
    assert rms(np.degrees(o["alpha_ref"]) - d["alpha_ref_deg"]) < 0.1    # achieved 0.049 deg


def test_c1_derivatives_consistent(c1):
    d, o = c1
    t = d["t"]
    for k in ("u_b", "r", "z_u", "varphi"):
        fd = np.gradient(o[f"{k}_ref"], t)
        sc = np.abs(o[f"{k}_dot"]).max()
        assert np.max(np.abs(fd - o[f"{k}_dot"])) < 0.05 * sc, k


def _raw_reference(p, t: float) -> dict:
    """The schedule's raw setpoints at one time, written out plainly (as before the speed-up)."""
    vel = t >= p.t_velocity - 1e-9
    u_b0 = p.u_b_setpoint if vel else 0.0
    if t < p.t_reposition - 1e-9:
        r0, z0 = p.r_hover, p.z_u_hover
    else:
        r0, z0 = (p.r_pull if vel else p.r_approach), p.z_u_pull
    if p.varphi_rate > 0:
        phi0 = min(max(t - p.t_azimuth, 0.0) * p.varphi_rate, p.varphi_final)
    else:
        phi0 = p.varphi_final if t >= p.t_azimuth - 1e-9 else 0.0
    return {"u_b0_filter_input": u_b0 if t >= p.t_couple - 1e-9 else 0.0, "r_0": r0, "z_u0": z0, "varphi_0": phi0}


def _run_reference(s: Schedule, ts: np.ndarray, substeps: int) -> dict:
    """``Schedule.run`` as a plain loop: the four filters stepped one substep at a time."""
    dt = (ts[1] - ts[0]) / substeps if len(ts) > 1 else 0.002
    fl = s.filters(dt)
    keys = {"u_b": "u_b0_filter_input", "r": "r_0", "z_u": "z_u0", "varphi": "varphi_0"}
    out = {f"{k}_{x}": np.zeros(len(ts)) for k in keys for x in ("ref", "dot", "ddot")}
    for j in range(int(round(ts[0] / dt)) if ts[0] > 0 else 0):
        for k, name in keys.items():
            fl[k].step(_raw_reference(s.p, j * dt)[name])
    for i in range(len(ts)):
        rw = _raw_reference(s.p, ts[i])
        for k, name in keys.items():
            out[f"{k}_ref"][i], out[f"{k}_dot"][i], out[f"{k}_ddot"][i] = fl[k].derivatives(rw[name])
        for j in range(substeps if i < len(ts) - 1 else 0):
            rw = _raw_reference(s.p, ts[i] + j * dt)
            for k, name in keys.items():
                fl[k].step(rw[name])
    return out


@pytest.mark.parametrize("name,ts,substeps", [
    ("C1", np.arange(2000) * 0.02, 10),              # every step of C1's schedule (azimuth at 35 s)
    ("E1", np.arange(3500) * 0.02, 10),              # the azimuth ramp of Section 4.4 from 45 s
    ("C1", 0.7 + np.arange(300) * 0.05, 7),          # a grid starting late, another substep count
    ("C1", np.array([3.0]), 10),                      # a single instant
])
def test_run_equals_the_plain_substep_loop(name, ts, substeps):
    from tethered_uav.scenarios import config
    from tethered_uav.scenarios.run import setup
    s = setup(config.load(name), duration=1.0)[1].schedule        # z_u_pull resolved from the draft
    fast, plain = s.run(ts, substeps), _run_reference(s, ts, substeps)
    for k, v in plain.items():
        assert np.max(np.abs(fast[k] - v)) <= 1e-12 * max(1.0, np.max(np.abs(v))), k
    for k in ("u_b0_filter_input", "r_0", "z_u0", "varphi_0"):
        assert np.array_equal(fast[k], [_raw_reference(s.p, t)[k] for t in ts]), k


def test_wrap_agrees_for_casadi_and_numpy_and_keeps_the_divisors_sign():
    import casadi as ca

    from tethered_uav.control.filters import wrap
    x = np.array([-7.0, -np.pi, -1.0, 0.0, np.pi - 1e-12, np.pi, 4.0, 13.0])
    expected = np.array([(v + np.pi) % (2 * np.pi) - np.pi for v in x])      # Python's float modulo
    assert np.array_equal(wrap(x), expected)
    s = ca.SX.sym("s")
    f = ca.Function("w", [s], [wrap(s)])
    assert np.allclose([float(f(v)) for v in x], expected, rtol=0, atol=1e-15)
    assert np.all((expected >= -np.pi) & (expected < np.pi))
