"""The switches of the authors' controller mechanisms (authors-code.md) added to the DSVCS: for each,
on against off, the change it claims, checked against an independent computation (a filter or a
law recomputed here)."""
from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np
import pytest

from tethered_uav.control import laws as L
from tethered_uav.control.dsvcs import ATT_FILTER, DSVCS, INPUTS, RATE_BOUNDS, RATE_OF
from tethered_uav.control.references import LowPass
from tethered_uav.control.sensors import RATE_SIGNALS, SIGNALS, SensorSpec
from tethered_uav.scenarios import config, presets
from tethered_uav.scenarios import run as R
from tethered_uav.sim.plant import Plant


def _ctl(**options) -> DSVCS:
    plant, ctl, *_ = R.setup(config.load("C1"), noise=False)
    return dataclasses.replace(ctl, rows=[], **options)


def _state(plant: Plant, r: float | None = None, u: float = 0.0) -> np.ndarray:
    x = plant.state(alpha=np.pi / 4, x_b_d=u)
    if r is not None:
        x[plant.names.index("r")] = r
    x[plant.names.index("z_b")] = plant.floating_z_b(x)
    return x


def _lags(u: float, n: int, k: float, order: int) -> float:
    """n steps of `order` cascaded backward-Euler lags y += k (input - y), from rest at 0."""
    y = np.zeros(order)
    for _ in range(n):
        for i in range(order):
            y[i] += k * ((u if i == 0 else y[i - 1]) - y[i])
    return y[-1]


@pytest.mark.parametrize("blend", ["smoothstep", "authors"])
def test_mode_blend_weight_follows_the_flag_through_two_lags_or_a_ramp(blend):
    """Taut in velocity mode from rest: the authors' weight is the flag through 1/(0.1 s + 1)^2 (two
    backward-Euler lags); the default ramps at dt/0.1 a period through a smoothstep."""
    ctl = _ctl(mode_blend=blend)
    x, k0 = _state(ctl.plant), int(round(20.0 / ctl.dt))
    ctl.k = k0
    for k in range(k0, k0 + 8):
        ctl(k * ctl.dt, x, True)
    w = ctl.logged("w")
    g = ctl.dt / (ctl.blend_time + ctl.dt)
    for n in range(1, 9):
        s = min(n * ctl.dt / ctl.blend_time, 1.0)
        expect = _lags(1.0, n, g, 2) if blend == "authors" else s * s * (3 - 2 * s)
        assert w[n - 1] == pytest.approx(expect, rel=1e-12)


def test_differenced_reference_rates_are_bounded_differences():
    """alpha_bar's rate (alpha_bar - previous) / dt within +-1 rad/s, its acceleration the difference of
    that within +-2 rad/s^2; varphi_bar's acceleration the bounded difference of its rate."""
    ctl, dt = _ctl(reference_rates="authors"), 0.02
    b1, b2 = RATE_BOUNDS
    for a1, ad0, vd1, vd0 in ((0.80, 0.1, 0.30, 0.29), (0.90, 0.0, 0.0, 0.5), (0.7999, -0.004, 0.1, 0.1)):
        c = {"first": 0.0, "abar_prev": ca.DM([0.8, ad0]), "vd_prev": vd0}
        new, ref = {}, {"varphi_dot": vd1}
        out = np.asarray(ctl._differenced_rates(c, new, ca.DM([a1, 9.0, 9.0]), ref)).ravel()
        rate = np.clip((a1 - 0.8) / dt, -b1, b1)
        assert out == pytest.approx([a1, rate, np.clip((rate - ad0) / dt, -b2, b2)], rel=1e-12)
        assert float(ref["varphi_ddot"]) == pytest.approx(np.clip((vd1 - vd0) / dt, -b2, b2), rel=1e-12)


@pytest.mark.parametrize("accel", [0.5, 20.0])
def test_authors_tilt_feedforward_is_the_filtered_rate_and_bounded_acceleration(accel):
    """A tilt command 0.5 a t^2 + 0.1 t: after the filters settle (1 s), the rate through s/(s/40 + 1)
    (backward Euler) lags the true rate a t + 0.1 by 1/40 + dt/2 (its steady error on a parabola, solved
    by hand), the acceleration through the 40/60 rad/s cascade is a, bounded to +-5 rad/s^2."""
    ctl = _ctl(attitude_ff="authors")
    dt, n = ctl.dt, 50
    c = {"first": 1.0, "att_f": ca.DM.zeros(6)}
    for k in range(n + 1):
        tc = ca.DM([0.5 * accel * (k * dt) ** 2 + 0.1 * k * dt, 0.0])
        new = {}
        rate, acc = (np.asarray(v).ravel() for v in ctl._tilt_feedforward(c, new, tc))
        c = {"first": 0.0, "att_f": new["att_f"]}
    t = n * dt
    assert rate[0] == pytest.approx(accel * (t - ATT_FILTER[0] - dt / 2) + 0.1, rel=1e-9) and rate[1] == 0.0
    assert acc[0] == pytest.approx(min(accel, ATT_FILTER[2]), rel=1e-6) and acc[1] == 0.0


def test_authors_cp_terms_drop_m_cps_off_diagonal_and_weight_h_cp1():
    """(58) as coded: with w = 1, U = b^-1 (diag(M) nu - Phi T - H) with the derived law's nu (read
    back from its U); H_cp,1 is weighted by the input w_H (1 here)."""
    plant = Plant()
    terms = plant.model.casadi("terms_cp")
    X1, X2 = np.array([7.0, 0.8, 0.1]), np.array([0.0, 0.05, -0.02])
    R_ = np.column_stack([X1, np.zeros(3), np.zeros(3)])
    M, Phi, H, b = (np.asarray(o) for o in terms(X1, X2, 0.1, 0.0, np.zeros(3), plant.p)[:4])
    Phi, H = Phi.ravel(), H.ravel()
    assert np.max(np.abs(M - np.diag(np.diag(M)))) > 1e-3       # the off-diagonal entries exist
    out = {}
    for cp in ("derived", "authors"):
        f = L.laws(plant.model, L.AUTHORS, None, cp)["outer"]
        out[cp] = np.asarray(f(X1, X2, 4.0, 0.1, 0.0, np.zeros(3), np.zeros(3), R_, [5.0, 0.0], np.zeros(3),
                               np.zeros(3), 20.0, 1.0, 0.0, plant.p, 1.0, 1.0, 0.0, 0.0)[3]).ravel()
    nu = np.linalg.solve(M, b @ out["derived"] + Phi * 20.0 + H)
    assert out["authors"] == pytest.approx(np.linalg.solve(b, np.diag(np.diag(M)) @ nu - Phi * 20.0 - H), rel=1e-9)
    with pytest.raises(ValueError, match="cp_terms"):
        L.laws(plant.model, L.AUTHORS, None, "printed")


def test_authors_buoy_cp_terms_weight_only_h_cp1s_buoy_acceleration_terms():
    """cp_terms = "authors_buoy": M_cp diagonal as "authors"; w_H weights only what H_cp,1 gains from the
    buoy's acceleration (dv_b, a_b). So with w_H = 1 it is "authors"; with the buoy unaccelerated w_H
    does nothing; and the radial force moves by exactly -(H_cp,1(dv_b, a_b) - H_cp,1(0, 0)) (b_11 = 1, w = 1)."""
    plant = Plant()
    terms = plant.model.casadi("terms_cp")
    X1, X2 = np.array([7.0, 0.8, 0.1]), np.array([0.0, 0.05, -0.02])
    R_ = np.column_stack([X1, np.zeros(3), np.zeros(3)])
    dv_b, a_b = 0.7, np.array([0.3, -0.2, 1.1])
    laws = {cp: L.laws(plant.model, L.AUTHORS, None, cp)["outer"] for cp in ("authors", "authors_buoy")}

    def u_r(cp, w_H, dv, a):
        return np.asarray(laws[cp](X1, X2, 4.0, 0.1, dv, a, a, R_, [5.0, 0.0], np.zeros(3), np.zeros(3), 20.0,
                                   1.0, 0.0, plant.p, 1.0, w_H, 0.0, 0.0)[3]).ravel()

    assert u_r("authors_buoy", 1.0, dv_b, a_b) == pytest.approx(u_r("authors", 1.0, dv_b, a_b), rel=1e-12)
    assert u_r("authors_buoy", 0.0, 0.0, np.zeros(3)) == pytest.approx(u_r("authors_buoy", 1.0, 0.0, np.zeros(3)),
                                                                       rel=1e-12)
    H = lambda dv, a: float(np.asarray(terms(X1, X2, 0.1, dv, a, plant.p)[2])[0, 0])    # noqa: E731
    moved = u_r("authors_buoy", 1.0, dv_b, a_b)[0] - u_r("authors_buoy", 0.0, dv_b, a_b)[0]
    assert abs(H(dv_b, a_b) - H(0.0, np.zeros(3))) > 0.5
    assert moved == pytest.approx(-(H(dv_b, a_b) - H(0.0, np.zeros(3))), rel=1e-9)


def test_event_started_surge_reference_starts_when_the_tether_comes_taut():
    """With the event, u_b_bar stays 0 while the tether is slack in velocity mode and follows the
    schedule's filter (3 s + 1)^-3 from the first taut period on: u_b0 times the filter's exact step
    response at (k - k_taut) dt; without, it is the schedule's (started at t_couple)."""
    ctl = _ctl(ub_filter_start="event")
    plant, k0 = ctl.plant, int(round(20.0 / ctl.dt))
    ctl.k = k0
    slack, taut = _state(plant, r=plant.params["l"] - 0.5), _state(plant)
    for k in range(k0, k0 + 10):
        ctl(k * ctl.dt, slack, False)
    for k in range(k0 + 10, k0 + 110):
        ctl(k * ctl.dt, taut, True)
    ub = ctl.logged("u_b_ref")
    assert np.all(ub[:11] == 0.0)
    f = LowPass(*ctl.schedule.p.u_filter, dt=ctl.dt)
    n = np.arange(100)
    assert ub[10:] == pytest.approx(5.0 * f.step_response(n * ctl.dt), abs=1e-9)
    plain = _ctl()
    plain.k = k0
    for k in range(k0, k0 + 3):
        plain(k * ctl.dt, slack, False)
    assert plain.logged("u_b_ref") == pytest.approx(plain.refs["u_b_ref"][k0:k0 + 3], rel=1e-12)
    assert plain.refs["u_b_ref"][k0] > 1.0


def test_rate_noise_adds_the_derivative_of_the_error_to_the_rates():
    """A roll-angle error stepping by e at one period: with rate_noise k the measured roll rate gets
    k e / dt at that period only (the attitude law's k_D times it in the roll torque, through M_ur),
    nothing while the error is constant; k = 0: the true rates."""
    torques = {}
    for k_rate in (0.0, 0.5):
        ctl = _ctl(sensors=SensorSpec(enabled=False, rate_noise=k_rate))
        ctl.errors = np.zeros_like(ctl.errors)
        ctl.errors[5:, SIGNALS.index("phi_u")] = 1e-4
        x = _state(ctl.plant, r=ctl.plant.params["l"] - 0.5)
        torques[k_rate] = np.array([ctl(k * ctl.dt, x, False)[1:] for k in range(8)])
    d = torques[0.5] - torques[0.0]
    assert np.all(d[:5] == 0.0) and np.allclose(d[6:], 0.0, atol=1e-12)
    M_ur = np.asarray(ctl.plant.model.casadi("terms_ur")(np.array([1e-4, 0, 0]), np.zeros(3),
                                                        [ctl.plant.params["l"] - 0.5, np.pi / 4, 0], ctl.plant.p)[0])
    expect = M_ur @ np.array([-ctl.gains.kD_att[0] * 0.5 * 1e-4 / ctl.dt, 0, 0])
    assert d[5] == pytest.approx(expect, rel=1e-3, abs=1e-9)


def test_rate_noise_differentiates_the_filtered_held_errors_the_controller_receives():
    """With the authors' sensor chain (sensors.model "authors_run": sampled, held, low-passed errors) the
    rate errors are k times the finite difference of that same logged error sequence, per signal, at the
    control period; the GPS group's (20 Hz, two lags) is small against its sigma/dt."""
    k_rate = 0.25
    ctl = _ctl(dt=1 / 500, sensors=SensorSpec(model="authors_run", rate_noise=k_rate))
    E = ctl.errors[:400, :len(SIGNALS)]
    e, first, prev = ca.MX.sym("e", len(SIGNALS)), ca.MX.sym("first"), ca.MX.sym("prev", len(SIGNALS))
    new: dict = {}
    out = ctl._rate_errors({"first": first, "err_prev": prev}, new, e)(*SIGNALS)
    f = ca.Function("f", [e, first, prev], [out, new["err_prev"]])
    got, p = [], np.zeros(len(SIGNALS))
    for i, row in enumerate(E):
        d, p = f(row, float(i == 0), p)
        got.append(np.asarray(d).ravel())
    expect = np.vstack([np.zeros(len(SIGNALS)), k_rate * np.diff(E, axis=0) / ctl.dt])
    assert np.abs(np.asarray(got) - expect).max() <= 1e-9 * np.abs(expect).max()
    assert np.abs(expect).max() > 0.0
    x = SIGNALS.index("x_u")
    assert np.std(np.diff(E[:, x])) < 0.1 * np.std(E[:, x])        # the held, twice-lagged GPS error is smooth


def test_the_chains_rate_errors_are_the_controllers_rate_errors_and_only_with_the_chain():
    """sensors.model "authors_chain": each rate the controller measures errs by the chain's column
    (RATE_OF), on top of rate_noise's difference; any other model ignores those columns."""
    chain = ca.MX.sym("chain", len(RATE_SIGNALS))
    e, first, prev = ca.MX.sym("e", len(SIGNALS)), ca.MX.sym("first"), ca.MX.sym("prev", len(SIGNALS))
    rng = np.random.default_rng(5)
    cv, ev, pv = rng.normal(size=len(RATE_SIGNALS)), rng.normal(size=len(SIGNALS)), rng.normal(size=len(SIGNALS))
    for model, k_rate in (("authors_chain", 0.0), ("authors_chain", 0.25), ("authors_run", 0.25)):
        ctl = _ctl(dt=1 / 500, sensors=SensorSpec(model=model, rate_noise=k_rate))
        out = ctl._rate_errors({"first": first, "err_prev": prev}, {}, e, chain)(*RATE_OF)
        got = np.asarray(ca.Function("f", [e, first, prev, chain], [out])(ev, 0.0, pv, cv)).ravel()
        diff = np.array([k_rate * (ev - pv)[SIGNALS.index(n)] / ctl.dt if n in SIGNALS else 0.0 for n in RATE_OF])
        want = diff + (cv[[RATE_SIGNALS.index(RATE_OF[n]) for n in RATE_OF]] if model == "authors_chain" else 0.0)
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)


def test_a_body_rate_error_acts_as_that_much_more_true_rate_in_the_step():
    """The step measures the UAV's attitude rates as true + the chain's p_u, q_u, r_u: moving the error
    by d gives the same command as moving the true rate by d (the true rates enter nowhere else)."""
    ctl = _ctl(sensors=SensorSpec(model="authors_chain", bias_fraction=0.0, enabled=False))
    plant = ctl.plant
    x, c = _state(plant, r=plant.params["l"] - 0.5), ctl.initial_state()
    q = np.concatenate([plant.p, plant.env_at(0.0), plant.act])
    w = ctl.inputs(np.array([10]))
    step = ctl.step()
    for rate, col in (("phi_u_d", "p_u"), ("theta_u_d", "q_u"), ("psi_u_d", "r_u")):
        x1, w1 = x.copy(), w.copy()
        x1[plant.names.index(rate)] += 0.3
        w1[INPUTS.slices["rate_err"].start + RATE_SIGNALS.index(col)] += 0.3
        u_x, u_w, u_0 = (np.asarray(step(1.0, xx, 0.0, c, ww, q)[0]).ravel() for xx, ww in ((x1, w), (x, w1), (x, w)))
        np.testing.assert_allclose(u_w, u_x, rtol=1e-12, atol=1e-12)
        assert np.abs(u_w - u_0).max() > 1e-3         # the rate matters to the attitude law


def test_the_authors_preset_sets_the_mechanisms_that_run_c1_and_each_has_an_off_value():
    s = presets.resolve("authors")
    assert {k: s["controller"][k] for k in ("mode_blend", "reference_rates", "cp_terms", "ub_filter_start",
                                           "attitude_ff", "coupling_flags", "yaw_reference", "radial_hold")} == {
        "mode_blend": "authors", "reference_rates": "authors", "cp_terms": "authors_buoy", "ub_filter_start": "authors",
        "attitude_ff": "authors", "coupling_flags": "authors", "yaw_reference": "measured", "radial_hold": True}
    assert s["sensors"]["rate_noise"] == 0.0
    t = presets.resolve("tuned")
    assert (t["controller"]["mode_blend"], t["controller"]["ub_filter_start"], t["sensors"]["rate_noise"],
            t["controller"]["coupling_flags"], t["controller"]["yaw_reference"], t["controller"]["radial_hold"]) == (
        "smoothstep", "schedule", 0.0, "state_machine", "azimuth_ref", False)
    with pytest.raises(presets.PresetError, match="controller.attitude_ff"):
        presets.resolve("tuned", controller={"attitude_ff": "fast"})


def _authors_ctl(**options) -> DSVCS:
    return _ctl(**{"coupling_flags": "authors", "mode_blend": "authors", "ub_filter_start": "authors",
                   "tension_estimate": "authors", **options})


def test_the_pulling_flag_rises_at_l_minus_0_1_m_once_active_and_the_plant_taut_flag_weights_the_gain_schedule():
    """authors-code.md, "Coupling, as coded", on a scripted r rising 2 mm a period from l - 0.2 m in velocity
    mode (the plant slack): the law weight (the pulling flag through two 0.1 s lags) stays 0 until the first
    period with r >= l - 0.1 m and follows the two lags from there; T_hat stays 0 while the plant is slack,
    whatever the weight; the surge integrator is reset until the plant is taut."""
    ctl = _authors_ctl()
    plant, k0, l = ctl.plant, int(round(20.0 / ctl.dt)), ctl.plant.params["l"]
    ctl.k = k0
    r = l - 0.201 + 0.002 * np.arange(80)
    for k, rk in enumerate(r):
        ctl((k0 + k) * ctl.dt, _state(plant, r=min(rk, l)), False)
    w, T = ctl.logged("w"), ctl.logged("T_hat")
    k_pull = int(np.argmax(r >= l - 0.1))
    assert np.all(w[:k_pull] == 0.0) and w[k_pull] > 0.0
    g = ctl.dt / (ctl.blend_time + ctl.dt)
    assert w[k_pull + 9] == pytest.approx(_lags(1.0, 10, g, 2), rel=1e-12)
    assert np.all(T == 0.0)
    assert np.all(ctl.state.split(ctl._c)["I_cp"][0] == 0.0)
    # now the plant taut: T_hat is the authors' estimate, at least its smooth floor
    ctl(((k0 + len(r)) * ctl.dt), _state(plant), True)
    assert ctl.logged("T_hat")[-1] >= 3 * np.tanh((5.0 - 8.0) / 3) + 8 - 1e-12


def test_the_pulling_flag_holds_the_radial_pid_of_the_position_law():
    """authors-code.md, "Coupling, as coded": the pulling flag holds the radial PID. On a scripted r rising
    2 mm a period (r_dot 0.1 m/s) from l - 0.2 m in velocity mode: before the flag, the PID is live,
    -k_P e - k_I e_I - k_D e_dot of r (e against r_bar), its integrator taking the whole error; from the
    flag on (r >= l - 0.1 m), its output and integrator stand at the last period's, while e moves on."""
    ctl = _authors_ctl(radial_hold=True)
    plant, k0, l, g = ctl.plant, int(round(20.0 / ctl.dt)), ctl.plant.params["l"], ctl.gains
    ctl.k = k0
    r = l - 0.201 + 0.002 * np.arange(80)
    k_pull = int(np.argmax(r >= l - 0.1))
    pid, I = [], []
    for k, rk in enumerate(r):
        x = _state(plant, r=rk)
        x[plant.names.index("r_d")] = 0.1
        I0 = float(ctl.state.split(ctl._c)["I_dc"][0])
        ctl((k0 + k) * ctl.dt, x, False)
        c = ctl.state.split(ctl._c)
        pid.append(float(c["pid_r"][0]))
        I.append(float(c["I_dc"][0]))
        e, e_d = rk - ctl.refs["r_ref"][k0 + k], 0.1 - ctl.refs["r_dot"][k0 + k]
        if k < k_pull:
            assert pid[-1] == pytest.approx(-g.kP[0] * e - g.kI[0] * I0 - g.kD[0] * e_d, rel=1e-9)
            assert I[-1] == pytest.approx(I0 + ctl.dt * e, rel=1e-9)
    assert 0 < k_pull < len(r) - 10 and np.all(ctl.logged("w")[k_pull:] > 0.0)
    assert np.all(np.array(pid[k_pull:]) == pid[k_pull - 1]) and np.all(np.array(I[k_pull:]) == I[k_pull - 1])


def test_a_held_radial_pid_replaces_the_live_one_in_the_position_law():
    """laws.outer with hold_r = 1 and w = 0: u_r = b_11^-1 (M_11 (r_bar_dd + pid_r_held) - Phi_1 T - H_1) of
    (51)/(53), whatever the radial error; the other rows as with the live PID; hold_r = 0 is the live law."""
    plant = Plant()
    outer = L.laws(plant.model, L.AUTHORS)["outer"]
    M, Phi, H, b = (np.asarray(o) for o in plant.model.casadi("terms_dc")(
        [7.0, 0.8, 0.1], [0.3, 0.05, -0.02], np.zeros(3), plant.p))
    X1, X2 = np.array([7.0, 0.8, 0.1]), np.array([0.3, 0.05, -0.02])

    def U(hold, r_ref):
        R_ = np.column_stack([[r_ref, 0.78, 0.1], [0.0, 0.0, 0.0], [0.4, 0.0, 0.0]])
        out = outer(X1, X2, 4.0, 0.1, 0.0, np.zeros(3), np.zeros(3), R_, [0.0, 0.0], np.zeros(3), np.zeros(3), 20.0,
                    0.0, 0.0, plant.p, 1.0, 0.0, hold, -1.5)
        return np.asarray(out[3]).ravel(), float(out[4])

    held, live = U(1.0, 6.9), U(0.0, 6.9)
    assert held[0][0] == pytest.approx((M[0, 0] * (0.4 - 1.5) - Phi[0, 0] * 20.0 - H[0, 0]) / b[0, 0], rel=1e-9)
    assert U(1.0, 6.5)[0] == pytest.approx(held[0], rel=1e-12)
    assert held[0][1:] == pytest.approx(live[0][1:], rel=1e-12)
    e, e_d = 7.0 - 6.9, 0.3
    assert live[1] == pytest.approx(-L.AUTHORS.kP[0] * e - L.AUTHORS.kD[0] * e_d, rel=1e-12)
    assert live[0][0] == pytest.approx((M[0, 0] * (0.4 + live[1]) - Phi[0, 0] * 20.0 - H[0, 0]) / b[0, 0], rel=1e-9)


def test_the_authors_flags_are_inactive_before_the_request_and_at_short_r():
    """No pulling before the velocity request (t < 10 s, their T_init) or with r <= 4.81 m, even with the
    plant taut."""
    ctl = _authors_ctl()
    for k in range(5):                                   # t < 10 s: relative-position mode
        ctl(k * ctl.dt, _state(ctl.plant), True)
    short = _authors_ctl()
    short.k = int(round(20.0 / ctl.dt))
    for k in range(5):
        short((short.k) * ctl.dt, _state(short.plant, r=4.8), True)
    assert np.all(ctl.logged("w") == 0.0) and np.all(short.logged("w") == 0.0)


def test_the_authors_surge_reference_starts_on_speed_error_and_r_within_5_cm():
    """ub_filter_start = "authors": u_b_bar's filter input is the request from the first period with
    u_b0 - u_b >= 1 m/s and l - r < 0.05 m (latched), not before; then the filter's exact step response."""
    ctl = _authors_ctl()
    plant, k0, l = ctl.plant, int(round(20.0 / ctl.dt)), ctl.plant.params["l"]
    ctl.k = k0
    for k in range(10):                                  # r short of l - 0.05: no start
        ctl((k0 + k) * ctl.dt, _state(plant, r=l - 0.06), False)
    for k in range(10, 15):                              # buoy within 1 m/s of the request: no start
        ctl((k0 + k) * ctl.dt, _state(plant, r=l - 0.01, u=4.5), False)
    for k in range(15, 65):
        ctl((k0 + k) * ctl.dt, _state(plant, r=l - 0.01, u=0.0), False)
    ub = ctl.logged("u_b_ref")
    assert np.all(ub[:16] == 0.0)
    f = LowPass(*ctl.schedule.p.u_filter, dt=ctl.dt)
    assert ub[15:] == pytest.approx(5.0 * f.step_response(np.arange(50) * ctl.dt), abs=1e-9)


def test_the_authors_tension_estimate_is_their_world_frame_vector_difference():
    """authors-code.md, "Tension estimate, as coded", at random buoy velocities and azimuth references:
    T_hat = max(D11(u_b_bar) |u_b_bar (cos varphi_bar, sin varphi_bar) - v_b,xy| / cos alpha_bar, 5 N), then
    3 tanh((T - 8)/3) + 8 under 8 N; D11 the generated surge damping at the floating draft."""
    rng = np.random.default_rng(4)
    ctl = _authors_ctl(ub_filter_start="schedule")           # u_b_bar the schedule's, near 5 m/s at 30 s
    plant = ctl.plant
    te, p = plant.model.casadi("tension_estimate"), plant.params
    h_im = p["m_b"] / (p["rho_w"] * p["l_b"] * p["h_b"])
    k0 = int(round(30.0 / ctl.dt))
    for _ in range(12):
        v = rng.uniform(-6, 6, 2)
        x = _state(plant)
        x[plant.names.index("x_b_d")], x[plant.names.index("y_b_d")] = v
        ctl.k = k0
        ctl(k0 * ctl.dt, x, True)
        u_ref, phi_ref = ctl.refs["u_b_ref"][k0], ctl.refs["varphi_ref"][k0]
        a_ref = ctl.logged("alpha_ref")[-1]
        D11 = float(te(x[:3], 0.0, np.zeros(3), u_ref, 0.0, 0.0, 0.0, h_im, plant.p)[1])
        T = max(D11 * np.hypot(u_ref * np.cos(phi_ref) - v[0], u_ref * np.sin(phi_ref) - v[1]) / np.cos(a_ref), 5.0)
        T = T if T >= 8.0 else 3 * np.tanh((T - 8) / 3) + 8
        assert ctl.logged("T_hat")[-1] == pytest.approx(T, rel=1e-12)


def test_the_authors_yaw_command_is_the_measured_azimuth():
    """yaw_reference = "measured": the yaw torque is the one of the attitude law with psi_u,c = varphi (the
    measured azimuth) instead of varphi_bar; with varphi = varphi_bar the two commands agree."""
    out = {}
    for yaw in ("azimuth_ref", "measured"):
        ctl = _ctl(yaw_reference=yaw, attitude_ff="differenced")
        k0 = int(round(50.0 / ctl.dt))
        ctl.k = k0
        x = _state(ctl.plant)
        x[ctl.plant.names.index("varphi")] = ctl.refs["varphi_ref"][k0] + 0.3
        x[ctl.plant.names.index("psi_u")] = ctl.refs["varphi_ref"][k0] + 0.3
        out[yaw] = ctl(k0 * ctl.dt, x, True)
    # psi_u sits on the measured varphi: its yaw error is zero with the measured reference only
    assert abs(out["measured"][3]) < abs(out["azimuth_ref"][3])


def test_the_authors_buoy_acceleration_is_the_second_derivative_of_the_buoy_position():
    """buoy_acceleration = "authors", without errors: the UAV's acceleration less the tether vector's
    second derivative equals the central second difference of the generated buoy position (9) along a
    smooth path of r_u, r, alpha, varphi (to O(dt) of the one-sided differences it takes of the rates)."""
    ctl = _ctl(buoy_acceleration="authors", sensors=SensorSpec(enabled=False))
    b = ctl.plant.model.casadi("buoy_from_uav")
    path = {"r_u": lambda t: np.array([2 * t + 0.3 * t ** 2, np.sin(t), 5 + 0.2 * np.cos(2 * t)]),
            "X1": lambda t: np.array([6.9 + 0.05 * np.sin(3 * t), 0.8 + 0.1 * t ** 2, 0.4 * t + 0.2 * np.sin(t)])}
    d = lambda f, t, h=1e-5: (f(t + h) - f(t - h)) / (2 * h)            # noqa: E731
    t0, dt = 0.7, ctl.dt
    new: dict = {}
    c = {"first": 0.0, "vu_prev": d(path["r_u"], t0 - dt), "x2_prev": d(path["X1"], t0 - dt)}
    got = ctl._buoy_acceleration(c, new, d(path["r_u"], t0), d(path["X1"], t0), path["X1"](t0),
                                 d(path["X1"], t0), lambda *n: ca.DM.zeros(len(n)))
    pos = lambda t: np.asarray(b(path["r_u"](t), np.zeros(3), path["X1"](t), np.zeros(3))[0]).ravel()  # noqa: E731
    h = 1e-3
    want = (pos(t0 + h) - 2 * pos(t0) + pos(t0 - h)) / h ** 2
    got = np.asarray(ca.evalf(got)).ravel()
    assert np.abs(want).max() > 0.5
    np.testing.assert_allclose(got, want, atol=15 * dt)       # one-sided differences: O(dt) x the jerk (< 15 m/s^3)
