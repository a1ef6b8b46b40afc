"""Tests of the hybrid plant (tethered_uav.plant) against independent physical truths.

Every expected value below is computed here from the paper's laws (Sections 2.4-2.7, Table 1)
or from first principles (hydrostatics, the linear heave oscillator, the ITTC skin-friction
line of MODEL.md, linear wave theory, the work-energy theorem, plastic impact of two bodies),
never from the plant's own generated functions.
"""
from __future__ import annotations

import numpy as np
import pytest
from formulas import R1, skin_friction_factor

from tethered_uav.model.generated import Waves
from tethered_uav.model.parameters import TABLE1, ParameterError
from tethered_uav.sim.plant import Actuators, Environment, Plant

P = TABLE1
G = P["g"]
M_U_G = P["m_u"] * P["g"]
HOVER = np.array([M_U_G, 0.0, 0.0, 0.0])
Z_EQ = P["h_b"] / 2 - P["m_b"] / (P["rho_w"] * P["l_b"] * P["h_b"])     # hydrostatic draft


@pytest.fixture(scope="module")
def plant() -> Plant:
    return Plant()


def hold(u):
    u = np.asarray(u, float)
    return lambda t, x, taut: u


def skin_friction(u: float, h_im: float) -> float:
    """(20) surge force D_S,1 u with the ITTC-1957 line as MODEL.md documents it."""
    return skin_friction_factor(u, h_im, P) * abs(u) * u


# 1 ------------------------------------------------------------------------------------------
def test_buoy_floats_at_hydrostatic_draft(plant):
    x0 = plant.state(z_b=Z_EQ + 0.01, alpha=0.8, r=4.0)         # slack, UAV far from the buoy
    res = plant.run(x0, hold(HOVER), 20.0, u_a0=HOVER)
    assert res.status == "completed"
    assert all(not tt for tt in res.taut) and not res.switches
    ups = res.series("Upsilon_im")[-1, 0]
    assert abs(ups - P["m_b"] / P["rho_w"]) <= 1e-4 * P["m_b"] / P["rho_w"]
    assert abs(res.state("z_b")[-1] - Z_EQ) <= 1e-4 * Z_EQ
    assert abs(res.state("z_b_d")[-1]) < 1e-4
    # the hovering UAV has not moved
    r_u = res.series("r_u")
    assert np.max(np.abs(r_u[-1] - r_u[0])) < 1e-6


# 2 ------------------------------------------------------------------------------------------
def test_heave_frequency_and_damping(plant):
    dt = plant.dt
    res = plant.run(plant.state(z_b=Z_EQ + 0.01, alpha=0.8, r=4.0), hold(HOVER), 4.0,
                    control_dt=dt, u_a0=HOVER)
    assert res.status == "completed"
    t, y = np.array(res.t), res.state("z_b") - Z_EQ
    k = P["rho_w"] * G * P["l_b"] * P["h_b"]
    M = P["m_b"] + P["a33"]
    wn, zeta = np.sqrt(k / M), P["b33"] / (2 * np.sqrt(k * M))
    # period from zero crossings (linear interpolation)
    i = np.where(np.sign(y[:-1]) != np.sign(y[1:]))[0]
    tc = t[i] - y[i] * (t[i + 1] - t[i]) / (y[i + 1] - y[i])
    Td = 2 * np.mean(np.diff(tc[:8]))
    # successive positive peaks (parabolic interpolation), log decrement over one period
    j = [m for m in range(1, len(y) - 1) if y[m] >= y[m - 1] and y[m] > y[m + 1] and y[m] > 0]
    peaks = []
    for m in j[:4]:
        a, b, c = y[m - 1], y[m], y[m + 1]
        peaks.append(b - 0.125 * (a - c) ** 2 / (a - 2 * b + c))
    delta = np.mean(np.log(np.array(peaks[:-1]) / np.array(peaks[1:])))
    zeta_fit = delta / np.sqrt(4 * np.pi ** 2 + delta ** 2)
    wn_fit = 2 * np.pi / (Td * np.sqrt(1 - zeta_fit ** 2))
    assert abs(wn_fit - wn) <= 0.02 * wn, (wn_fit, wn)
    assert abs(zeta_fit - zeta) <= 0.02 * zeta, (zeta_fit, zeta)


# 3 ------------------------------------------------------------------------------------------
def test_buoy_in_current_follows_quadratic_skin_friction():
    """Current 1 m/s towards +x (psi_1 = 0 exactly, so no rounding-level sway seeds the buoy's
    yaw instability in a relative flow, a22 > a11). With b11 = 0 (Table 1) the only surge force
    is the quadratic skin friction on the velocity relative to the water, so the approach is
    algebraic, not exponential: (m_b + a11) du/dt = -D_S,1(u - 1) (u - 1). That 1-D law is
    integrated here independently and the plant must follow it; sway and yaw stay zero.
    (Reaching 1 within 1e-2 would take ~1000 s; the tether is lengthened so it stays slack.)"""
    pl = Plant({"l": 200.0}, env=Environment(U_1=1.0, psi_1=0.0))
    res = pl.run(pl.state(z_b=Z_EQ, alpha=0.8, r=4.0), hold(HOVER), 20.0, u_a0=HOVER)
    assert res.status == "completed" and not res.switches
    t, xd = np.array(res.t), res.state("x_b_d")
    M, h_im, h, u, ref = P["m_b"] + P["a11"], P["h_b"] / 2 - Z_EQ, 0.002, 0.0, [0.0]
    f = lambda v: -skin_friction(v - 1.0, h_im) / M                           # noqa: E731
    for _ in range(len(t) - 1):
        for _ in range(10):
            k1 = f(u); k2 = f(u + h / 2 * k1); k3 = f(u + h / 2 * k2); k4 = f(u + h * k3)  # noqa: E702
            u += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        ref.append(u)
    assert np.max(np.abs(xd - np.array(ref))) < 1e-5
    assert 0.55 < xd[-1] < 0.7                   # moving with the current, still ~0.38 m/s behind
    assert np.max(np.abs(res.state("y_b_d"))) < 1e-9
    assert np.max(np.abs(res.state("psi_b"))) < 1e-9
    assert np.max(np.abs(res.state("z_b") - Z_EQ)) < 1e-6


def test_buoy_drifting_with_uniform_current_feels_no_force():
    """Galilean invariance: a buoy already moving with a uniform current has zero velocity
    relative to the water, so no hydrodynamic force or moment acts (Fossen's relative-velocity
    form); it must keep drifting at -1 m/s with its yaw unchanged, as it stays put in still
    water."""
    pl = Plant({"l": 200.0}, env=Environment(U_1=1.0, psi_1=np.pi))
    x0 = pl.state(z_b=Z_EQ, alpha=0.8, r=4.0, x_b_d=-1.0, psi_b=1e-3)
    res = pl.run(x0, hold(HOVER), 10.0, u_a0=HOVER)
    assert res.status == "completed"
    # exact in the arithmetic (measured: 0, 1.5e-20, 0): the water-relative velocity is zero
    assert np.max(np.abs(res.state("x_b_d") + 1.0)) < 1e-12
    assert np.max(np.abs(res.state("y_b_d"))) < 1e-12
    assert np.max(np.abs(res.state("psi_b") - 1e-3)) < 1e-12


# 4 ------------------------------------------------------------------------------------------
def test_towed_buoy_surge_balance():
    """Open-loop tow: constant thrust 60 N pitched 0.05 rad, zero torques (the UAV attitude
    stays fixed), taut. After the transient the buoy's horizontal balance is tether pull =
    skin-friction drag (20); a slow residual pendulum swing is averaged out over 40 s, where
    the exact momentum balance mean(pull - drag) = (m_b + a11) du_b / 40 s also holds. The
    vertical balance rho_w g Upsilon_im + T sin(alpha) = m_b g is checked too."""
    pl = Plant()
    u = np.array([60.0, 0.0, 0.0, 0.0])
    res = pl.run(pl.state(z_b=0.056, alpha=1.30, theta_u=0.05), hold(u), 80.0, u_a0=u)
    assert res.status == "completed" and not res.switches and all(res.taut)
    t = np.array(res.t)
    w = t >= 40.0
    T = np.array(res.T)[w]
    a, ph, pb = res.state("alpha")[w], res.state("varphi")[w], res.state("psi_b")[w]
    ub = res.series("uv_b")[w, 0]
    ups = res.series("Upsilon_im")[w, 0]
    h_im = ups / (P["l_b"] * P["h_b"])
    pull = T * np.cos(a) * np.cos(ph - pb)
    drag = np.array([skin_friction(v, h) for v, h in zip(ub, h_im)])
    tw = t[w]
    mean = lambda s: np.trapezoid(s, tw) / (tw[-1] - tw[0])                   # noqa: E731
    assert ub.min() > 1.5                                                    # a real tow
    assert abs(mean(pull) - mean(drag)) <= 0.02 * mean(drag), (mean(pull), mean(drag))
    inertia = (P["m_b"] + P["a11"]) * (ub[-1] - ub[0]) / (tw[-1] - tw[0])
    assert abs(mean(pull) - mean(drag) - inertia) <= 0.005 * mean(drag)
    heave = P["rho_w"] * G * ups + T * np.sin(a)
    assert abs(mean(heave) - P["m_b"] * G) <= 0.02 * P["m_b"] * G
    # the predicted steady speed from the drag law at the mean pull and draft
    lo, hi, target, h = 0.01, 10.0, mean(pull), mean(h_im)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if skin_friction(mid, h) < target else (lo, mid)
    assert abs(mean(ub) - lo) <= 0.02 * lo, (mean(ub), lo)


# 5 ------------------------------------------------------------------------------------------
def test_stokes_drift_of_one_wave():
    A, T, psi_w, z = 0.3, 5.0, 0.7, -0.4
    pl = Plant(env=Environment(waves=Waves((A,), (T,), (psi_w,), (0.3,))))
    x = pl.state(x_b=1.3, y_b=-0.7, z_b=z, alpha=0.8, r=4.0)
    N = 64                                  # periodic trapezoid: exact for the orbital harmonics
    U = np.mean([pl.aux(x, tk)["U_water"] for tk in np.arange(N) * T / N], axis=0)
    om = 2 * np.pi / T
    k = om ** 2 / G
    s = A ** 2 * om * k * np.exp(2 * k * z)
    expected = np.array([s * np.cos(psi_w), s * np.sin(psi_w)])
    assert np.max(np.abs(U[:2] - expected)) <= 1e-6 * s
    assert abs(U[2]) <= 1e-6 * s


# 6 ------------------------------------------------------------------------------------------
def test_rk4_against_cvodes():
    """Two wave components, open loop. (A current is left out: with constant thrust and no
    control the buoy then spins in yaw, a motion so unstable that it amplifies any
    integration error; that is a property of the open loop, not of the integrator.)"""
    env = Environment(waves=Waves((0.3, 0.2), (5.0, 3.0), (0.0, 1.0), (0.0, 0.5)))
    pl = Plant(env=env)
    x0, u = pl.state(z_b=0.06, alpha=0.785), np.array([60.0, 0.0, 0.0, 0.0])
    X = pl.rollout(x0, u, 10000)[499::500]
    R = pl.reference(x0, u, 20.0, 20)
    assert X.shape == R.shape == (20, len(pl.names))
    err = np.max(np.abs(X - R)) / np.max(np.abs(R))
    assert err <= 1e-4, err


# 7 ------------------------------------------------------------------------------------------
def test_slack_taut_slack_energy(plant):
    """Work-energy: E = K + U (pl.energy) + U_B with the buoyancy potential in closed form,
    U_B = -rho_w g int Upsilon_im dz_b = 1/2 rho_w g l_b h_b h_im^2 (valid for 0 < h_im < h_b,
    checked), never grows beyond the thrust work W = int (R1_u [0, 0, u_a1]) . v_u dt."""
    pl, dt = plant, plant.dt
    ctrl = lambda t, x, taut: np.array([70.0, 0, 0, 0]) if t < 1.5 else np.array([30.0, 0, 0, 0])  # noqa: E731
    res = pl.run(pl.state(z_b=Z_EQ, alpha=0.8, r=5.0, theta_u=0.3), ctrl, 2.5, control_dt=dt,
                 u_a0=np.array([70.0, 0, 0, 0]))
    assert res.status == "completed"
    kinds = [s for _, s in res.switches]
    assert "slack->taut" in kinds and "taut->slack" in kinds
    assert kinds.index("slack->taut") < len(kinds) - 1 - kinds[::-1].index("taut->slack")
    t, X, ua = np.array(res.t), np.array(res.x), np.array(res.u_a)
    h_im = res.series("Upsilon_im")[:, 0] / (P["l_b"] * P["h_b"])
    assert 0 < h_im.min() and h_im.max() < P["h_b"]
    E = np.array([pl.energy(xk, tk) for xk, tk in zip(X, t)])
    E += 0.5 * P["rho_w"] * G * P["l_b"] * P["h_b"] * h_im ** 2
    F = np.array([R1(*xk[5:8]) @ [0.0, 0.0, uk[0]] for xk, uk in zip(X, ua)])
    p = np.sum(F * res.series("v_u"), axis=1)
    dW = 0.5 * (p[1:] + p[:-1]) * np.diff(t)
    dE = np.diff(E)
    assert np.max(dE - dW) <= 1e-6                       # every step: only damping removes energy
    assert np.max((E - E[0]) - np.concatenate([[0.0], np.cumsum(dW)])) <= 1e-6
    # the step with the impact loses at least (nearly) the plastic-impact loss of K
    ts = next(ts for ts, s in res.switches if s == "slack->taut")
    k = int(np.searchsorted(t, ts)) - 1
    assert t[k] <= ts < t[k + 1]
    a, ph, pb, rd = X[k, 3], X[k, 4], X[k, 8], X[k, 19]
    loss = 0.5 * rd ** 2 / inverse_radial_mass(a, ph, pb)
    assert rd > 0.1 and loss > 0.05
    assert dE[k] - dW[k] <= -0.9 * loss, (dE[k] - dW[k], loss)


def inverse_radial_mass(alpha, varphi, psi_b):
    """1/m_u + e_r^T M_b^-1 e_r: the tether direction's inverse effective mass (tether at the
    two centres of gravity, buoy translational mass with its added masses, flat buoy)."""
    e = np.array([np.cos(alpha) * np.cos(varphi), np.cos(alpha) * np.sin(varphi), np.sin(alpha)])
    Rz = R1(0.0, 0.0, psi_b)
    Mb = Rz @ np.diag([P["m_b"] + P["a11"], P["m_b"] + P["a22"], P["m_b"] + P["a33"]]) @ Rz.T
    return 1 / P["m_u"] + e @ np.linalg.solve(Mb, e)


def test_plastic_impact_loss(plant):
    """The impact removes r_dot and loses exactly 1/2 r_dot^2 / (1/m_u + e_r^T M_b^-1 e_r)."""
    pl = plant
    x = pl.state(z_b=0.05, alpha=0.6, varphi=0.4, psi_b=0.7, theta_u=0.2, x_b_d=0.3, y_b_d=-0.2,
                 z_b_d=0.1, alpha_d=0.5, varphi_d=-0.3, r_d=2.0, psi_b_d=0.2, theta_u_d=0.1)
    xp = np.asarray(pl.model["impact"](x, pl.p, 0.0, pl.env_at(0.0))).ravel()
    assert np.array_equal(xp[:10], x[:10])
    v_u = lambda xx: pl.aux(xx, 0.0)["v_u"]                                  # noqa: E731
    r_u, r_b = pl.aux(x, 0.0)["r_u"], x[:3]
    e = (r_u - r_b) / np.linalg.norm(r_u - r_b)
    assert abs(np.dot(v_u(xp) - xp[10:13], e)) < 1e-10           # no relative radial velocity left
    dK = pl.energy(xp) - pl.energy(x)
    loss = 0.5 * 2.0 ** 2 / inverse_radial_mass(0.6, 0.4, 0.7)
    assert dK < 0 and abs(dK + loss) <= 1e-8 * loss, (dK, loss)


# 8 ------------------------------------------------------------------------------------------
def test_invalid_parameters():
    with pytest.raises(ParameterError, match="m_b"):
        Plant({"m_b": 60})
    with pytest.raises(ParameterError, match=r"\bl\b"):
        Plant({"l": 0.1})


# 9 ------------------------------------------------------------------------------------------
def test_uav_falls_into_sea_stops_and_keeps_data(plant):
    res = plant.run(plant.state(z_b=Z_EQ, alpha=0.8, r=5.0), hold(np.zeros(4)), 5.0, u_a0=HOVER)
    assert "UAV at or below the sea surface" in res.status
    assert len(res.t) > 1 and len(res.x) == len(res.t) == len(res.aux)
    assert res.series("r_u")[-1, 2] <= res.series("zeta_u")[-1, 0]
    assert res.t[-1] < 5.0 and np.all(np.isfinite(np.array(res.x)))


def test_buoy_lifted_clear_stops_a_strict_plant_and_keeps_data():
    pl = Plant(actuators=Actuators(u1_max=1000.0), strict=True)
    res = pl.run(pl.state(z_b=Z_EQ, alpha=1.2), hold([800.0, 0, 0, 0]), 5.0, u_a0=HOVER)
    assert "buoy lifted clear" in res.status
    assert len(res.t) > 1 and res.taut[-1]
    assert res.series("Upsilon_im")[-1, 0] <= 0
    # by default the lift is recorded and the run goes on (the buoy hangs below the climbing UAV)
    free = Plant(actuators=Actuators(u1_max=1000.0)).run(pl.state(z_b=Z_EQ, alpha=1.2), hold([800.0, 0, 0, 0]), 5.0,
                                                         u_a0=HOVER)
    assert free.status == "completed" and free.excursions["water_exits"] == 1
    assert free.excursions["exit_times_s"][0] == pytest.approx(res.t[-1], abs=1e-9)
    assert free.excursions["airborne_time_s"] == pytest.approx(5.0 - res.t[-1], abs=1e-9)


def test_environment_functions_agree_with_the_plant_at_the_buoy():
    """sea_surface (11) and water_velocity (12)+(14) are the plant's own water at the buoy."""
    env = Environment(Waves(A=(0.75, 0.3), T=(5.7, 4.0), psi_w=(0.0, 0.5), sigma=(np.pi, 0.2)), U_1=1.0, psi_1=2.0)
    plant = Plant({}, env=env)
    rng = np.random.default_rng(3)
    for _ in range(5):
        x = plant.state(alpha=0.7, r=7.0)
        x[:3] = rng.uniform(-20, 20, 3) * [1, 1, 0.02]
        t = float(rng.uniform(0, 50))
        a = plant.aux(x, t)
        xyz = x[:3]
        zeta = float(plant.model["sea_surface"](xyz, t, plant.p, plant._env0))
        U = np.asarray(plant.model["water_velocity"](xyz, t, plant.p, plant._env0)).ravel()
        assert abs(zeta - a["zeta_b"][0]) < 1e-12
        np.testing.assert_allclose(U, a["U_water"], atol=1e-12)


def test_the_tether_switching_thresholds():
    """taut_margin: slack -> taut once r reaches l + taut_margin (the crossing located there), so the
    snap comes later by taut_margin / r_dot; slack_tension (<= 0): taut -> slack once T falls below it,
    so the taut model holds a tether in compression down to it."""
    ctrl = lambda t, x, taut: np.array([70.0, 0, 0, 0]) if t < 1.5 else np.array([30.0, 0, 0, 0])  # noqa: E731
    runs = {}
    for margin, t_slack in ((0.0, 0.0), (0.02, -2.0)):
        pl = Plant(params={"taut_margin": margin, "slack_tension": t_slack})
        x0 = pl.state(z_b=Z_EQ, alpha=0.8, r=5.0, theta_u=0.3)
        runs[margin] = (pl, pl.run(x0, ctrl, 2.5, control_dt=pl.dt, u_a0=np.array([70.0, 0, 0, 0])))
    (p0, r0), (p1, r1) = runs[0.0], runs[0.02]
    snap = {m: next(ts for ts, s in r.switches if s == "slack->taut") for m, (_, r) in runs.items()}
    k = int(np.searchsorted(r0.t, snap[0.0])) - 1
    r_dot = np.array(r0.x)[k, p0.names.index("r_d")]
    assert r_dot > 0.1
    assert snap[0.02] - snap[0.0] == pytest.approx(0.02 / r_dot, rel=0.05)
    # r never exceeds l + margin while slack (to one step of r_dot dt), and is l once taut
    l, ir = P["l"], p1.names.index("r")
    X1, taut1 = np.array(r1.x), np.array(r1.taut, bool)
    assert X1[~taut1, ir].max() <= l + 0.02 + 1e-9 and np.abs(X1[taut1, ir] - l).max() < 1e-9
    # goes slack only once the tension is below slack_tension: taut records hold T >= -2 N, some of them < 0
    T1, T0 = np.array(r1.T), np.array(r0.T)
    assert any(s == "taut->slack" for _, s in r1.switches)
    assert -2.0 <= T1[taut1].min() < 0.0 and T0[np.array(r0.taut, bool)].min() >= 0.0


def test_the_authors_snap_keeps_every_rate_but_the_radial_one():
    """impact = "authors": at slack -> taut the bodies keep their rates (the buoy its velocity) and only
    r_dot is dropped; the plastic impact instead shares the radial momentum, so the buoy's velocity jumps."""
    ctrl = lambda t, x, taut: np.array([70.0, 0, 0, 0])            # noqa: E731
    jump = {}
    for impact in ("plastic", "authors"):
        pl = Plant(impact=impact)
        res = pl.run(pl.state(z_b=Z_EQ, alpha=0.8, r=5.0, theta_u=0.3), ctrl, 1.5, control_dt=pl.dt,
                     u_a0=np.array([70.0, 0, 0, 0]))
        ts = next(ts for ts, s in res.switches if s == "slack->taut")
        t, X = np.array(res.t), np.array(res.x)
        k = int(np.searchsorted(t, ts)) - 1
        ib = [pl.names.index(n) for n in ("x_b_d", "y_b_d", "z_b_d")]
        # the buoy's velocity change over the snap step; the tension after the snap bounds what the
        # dynamics alone can do in one step, T dt / m_b
        T = max(res.T[k + 1], res.T[k + 2])
        jump[impact] = (np.linalg.norm(X[k + 1, ib] - X[k, ib]), 2 * T * pl.dt / P["m_b"], X[k, pl.names.index("r_d")])
    (p_jump, p_bound, rd), (a_jump, a_bound, _) = jump["plastic"], jump["authors"]
    assert rd > 0.1 and p_jump > 5 * p_bound                    # the plastic impact: a jump
    assert a_jump <= a_bound                                     # the authors': the dynamics only
    with pytest.raises(ValueError, match="impact"):
        Plant(impact="elastic")
