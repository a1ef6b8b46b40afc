"""The NMPC (control/nmpc.py, control/handover.py) against independent truths: IPOPT's
full-convergence solution of the same problem, the constraints' own definitions evaluated on the
solution, and the closed loop with a forced slack episode."""
from __future__ import annotations

import numpy as np
import pytest

from tethered_uav.control import handover, nmpc
from tethered_uav.model.environment import Actuators
from tethered_uav.scenarios import config
from tethered_uav.scenarios import run as scenarios
from tethered_uav.sim.columns import table
from tethered_uav.sim.trim import trim

U_B, ALPHA, CURRENT = 3.0, np.radians(45.0), (1.0, np.pi)


# the tests of the module's OCP on one xdist worker: its fixture (trim, OCP, IPOPT) built once
SHARES_THE_PROBLEM = pytest.mark.xdist_group("nmpc_problem")


@pytest.fixture(scope="module")
def problem():
    """The OCP at a steady tow (Table 1, the paper's coupling, calm water with a current), the
    references at the trim, and IPOPT's solution from the trim state."""
    tr = trim(U_B, ALPHA, 0.0, "table1", current=CURRENT, coupling="paper")
    plant = tr.plant
    ocp = nmpc.OCP(plant, nmpc.Settings())
    q = np.concatenate([plant.p, plant.model.env_vector(U_1=CURRENT[0], psi_1=CURRENT[1]), plant.act])
    z_u = plant.aux(tr.plant_state(), 0.0)["r_u"][2]
    refs = np.tile([[U_B], [0.0], [z_u], [0.0], [0.0]], (1, ocp.s.N + 1))
    x_trim = np.concatenate([tr.x, tr.u])
    solver = ocp.nlp_solver()
    return tr, ocp, q, refs, x_trim, solver


def _nlp(ocp, solver, x_hat, refs, q, w0):
    lbw, ubw = ocp.fixed(x_hat)
    sol = solver(x0=w0, p=ocp.parameters(x_hat, 0.0, refs, q), lbx=lbw, ubx=ubw, lbg=ocp.lbg, ubg=ocp.ubg)
    assert solver.stats()["success"], solver.stats()["return_status"]
    return np.asarray(sol["x"]).ravel()


def _u0(ocp, w):
    return ocp.split(w)[1][0, :ocp.nu]


@SHARES_THE_PROBLEM
def test_the_rtis_stage_form_is_the_generated_step(problem):
    """``OCP.rk4_stages`` (RK4 around the generated rate with the plant's switches built in, its Jacobians by the chain
    against ``OCP.rk4`` (the generated ``step_taut``, SX AD of the whole step) at random states and
    commands around the trim: the same step and Jacobians to rounding."""
    tr, ocp, q, refs, x_trim, solver = problem
    stages, rng = ocp.rk4_stages(), np.random.default_rng(5)
    for _ in range(5):
        x = x_trim + 0.05 * rng.standard_normal(ocp.nx)
        args = (x, tr.u + rng.uniform(-5, 5, ocp.nu), rng.uniform(0, 30), q)
        for a, b in zip(ocp.rk4(*args), stages(*args)):
            a, b = np.asarray(a), np.asarray(b)
            np.testing.assert_allclose(b, a, rtol=0, atol=1e-12 * max(1.0, np.abs(a).max()))


@pytest.mark.slow
@SHARES_THE_PROBLEM
def test_one_qp_matches_the_nlp_first_step_near_the_trim(problem):
    """From the NLP's solution at the trim, one Gauss-Newton QP for a perturbed state gives the
    perturbed NLP's first command within 5 % of the NLP's own step; iterated, the QPs converge to
    the NLP's solution (the Gauss-Newton fixed point is the NLP's KKT point). The one-step error is
    not of second order: Gauss-Newton leaves out the residuals' curvature, a first-order error in
    proportion to the cost residual at the solution (nonzero here: the weighted terms compromise),
    about 1 % of the step at the default weights (0.015, 0.003, 0.011 of it at d = 0.01, 0.005, 0.0025)."""
    tr, ocp, q, refs, x_trim, solver = problem
    w_star = _nlp(ocp, solver, x_trim, refs, q, ocp.guess(x_trim, tr.u))
    rti = nmpc.RTI(ocp, 0.02)
    errors = []
    for d in (0.005, 0.0025):
        x_hat = x_trim.copy()
        x_hat[ocp.names.index("alpha")] += d
        x_hat[ocp.names.index("varphi_d")] += d
        w_nlp = _nlp(ocp, solver, x_hat, refs, q, w_star)
        rti.w = w_star.copy()
        assert rti.iterate(x_hat, 0.0, refs, q)[0]
        step = np.linalg.norm(_u0(ocp, w_nlp) - _u0(ocp, w_star))
        errors.append(np.linalg.norm(_u0(ocp, rti.w) - _u0(ocp, w_nlp)) / step)
        for _ in range(15):
            assert rti.iterate(x_hat, 0.0, refs, q)[0]
        np.testing.assert_allclose(_u0(ocp, rti.w), _u0(ocp, w_nlp), rtol=0, atol=1e-6 * max(1.0, step))
    assert max(errors) < 0.05, errors


@pytest.mark.slow
@SHARES_THE_PROBLEM
def test_constraints_hold_at_the_limits(problem):
    """A surge reference beyond what the UAV can pull within its limits, from the trim: the QP's
    step puts the thrust on its bound, every bound holds exactly and the step satisfies each
    linearised soft constraint (30)-(32) and tilt row, evaluated here from the QP's own data, with
    its slack; the predicted states follow the linearised continuity."""
    tr, ocp, q, refs, x_trim, solver = problem
    fast = refs.copy()
    fast[0] = 6.0
    rti = nmpc.RTI(ocp, 0.02)
    rti.w = ocp.guess(x_trim, tr.u)
    w0 = rti.w.copy()
    (H, g, A, lba, uba, lbv, ubv), (M, m) = rti.linearise(x_trim, 0.0, fast, q)
    assert rti.iterate(x_trim, 0.0, fast, q)[0]
    X0, V0 = ocp.split(w0)
    X, V = ocp.split(rti.w)
    dv = (V - V0).ravel()
    u = V[:, :ocp.nu]
    assert np.isclose(u[:, 0].max(), tr.plant.act[1], rtol=1e-9)          # on the thrust limit
    assert np.all(u[:, 0] >= 0) and np.all(u[:, 0] <= tr.plant.act[1])
    assert np.all(np.abs(u[:, 1:]) <= np.asarray(ocp.s.torque_max))
    assert np.all(V[:, ocp.nu:] >= 0)
    assert np.all(A @ dv >= lba - 1e-6)
    np.testing.assert_allclose(X, X0 + M @ dv + m, atol=1e-9)
    np.testing.assert_allclose(X[0], x_trim, atol=1e-12)                  # the initial value


class Kick:
    """The NMPC controller with the thrust cut for ``length`` s from ``at``: the tether goes slack."""

    def __init__(self, inner, at: float, length: float):
        self.inner, self.at, self.length, self.dt = inner, at, length, inner.dt

    def __call__(self, t, x, taut):
        u = self.inner(t, x, taut)
        return np.array([0.0, *u[1:]]) if self.at <= t < self.at + self.length else u

    def report(self, n):
        return self.inner.report(n)


@pytest.mark.slow
def test_the_warm_start_survives_a_slack_episode():
    """C1 without noise: the NMPC takes over, a thrust cut slackens the tether, the DSVCS takes
    the UAV back and re-couples, and the NMPC resumes from its kept solution: every QP after the
    resumption succeeds and the surge tracks its reference again."""
    sc = config.load("C1", ["noise=false", "control='nmpc'"])
    plant, dsvcs, x0, hover, _ = scenarios.setup(sc, duration=26.0)
    ctl = handover.NMPCController(dsvcs, nmpc.Settings(), u_a0=hover)
    res = plant.run(x0, Kick(ctl, 20.5, 0.3), 26.0, u_a0=hover)
    assert res.status == "completed"
    kinds = [k for _, k in ctl.handovers]
    assert kinds[:3] == ["dsvcs->nmpc", "nmpc->dsvcs", "dsvcs->nmpc"], ctl.handovers
    assert ctl.handovers[0][0] < 20.5
    assert any(kind == "taut->slack" and t > 20.5 for t, kind in res.switches)
    back = ctl.handovers[2][0]
    s = ctl.rti.stats
    after = np.array(s.t) >= back
    assert after.sum() > 50 and all(np.array(s.success)[after])
    cols = table(plant, ctl, res)
    late = cols["t"] > 25.0
    assert np.max(np.abs(cols["u_b"][late] - cols["u_b_ref"][late])) < 0.05


@pytest.mark.slow
def test_a_run_never_violates_the_nmpc_constraints():
    """C2 (waves, gust, sensor noise on the DSVCS) with the NMPC, checked on its results: the
    checker finds nothing, and it does find a thrust command beyond the bound planted in a copy."""
    sc = config.load("C2", ["control='nmpc'"])
    res = scenarios.run(sc, duration=25.0)
    assert res.completed
    u1_max = Actuators().u1_max
    assert handover.violations(res.columns, res.meta, u1_max) == []
    pp = res.meta["solver"]["per_period"]
    applied = np.array(pp["applied"], bool)
    assert applied.sum() > 300 and all(np.array(pp["success"], bool)[applied])
    bad = dict(res.columns)
    bad["u1_cmd"] = bad["u1_cmd"].copy()
    bad["u1_cmd"][-1] = 130.0
    assert handover.violations(bad, res.meta, u1_max)


@pytest.mark.slow
def test_the_nmpc_keeps_e7s_tether_taut_through_its_high_waves():
    """E7 (one 1.65 m wave of 8 s, S2) to t = 60 s: the NMPC takes over at about 34 s and, through the
    three crests that follow, the results show a taut tether, a wet buoy and every bound kept."""
    res = scenarios.run(config.load("E7", ["control='nmpc'"]), duration=60.0)
    assert res.completed, res.status
    s = res.meta["solver"]
    assert [k for _, k in s["handovers"]] == ["dsvcs->nmpc"] and s["handovers"][0][0] < 40.0
    assert handover.violations(res.columns, res.meta, Actuators().u1_max) == []
    after = res.columns["t"] >= s["handovers"][0][0]
    assert res.columns["T"][after].min() > 0


def test_settings_reject_bad_values():
    with pytest.raises(ValueError, match="qp_solver"):
        nmpc.Settings(qp_solver="nope")
    with pytest.raises(ValueError, match="nmpc.N"):
        nmpc.Settings(N=1)
    with pytest.raises(ValueError, match="nmpc.iterations"):
        nmpc.Settings(iterations=0)
    with pytest.raises(ValueError, match="nmpc.immersion_slack"):
        nmpc.Settings(immersion_slack=-1.0)
    with pytest.raises(ValueError, match="nmpc.tilt_margin"):
        nmpc.Settings(tilt_margin=np.pi / 4)


def test_controller_key_and_option(capsys):
    from tethered_uav import cli
    with pytest.raises(config.ConfigError, match="control 'mpc' is unknown"):
        config.load("C2", ["control='mpc'"])
    with pytest.raises(config.ConfigError, match="nmpc.horizn: unknown key"):
        config.load("C2", ["nmpc.horizn=3"])
    assert config.load("C2", ["control='nmpc'", "nmpc.N=12"]).nmpc == {"N": 12}
    with pytest.raises(SystemExit) as err:
        cli.main(["run", "C2", "--controller", "mpc"])
    assert err.value.code == 2
    assert cli.main(["run", "C2", "--controller", "nmpc", "--set", "nmpc.qp_solver='nope'", "--quiet"]) == 2
    assert "nmpc.qp_solver 'nope' is unknown" in capsys.readouterr().err


@pytest.mark.slow
def test_the_nmpc_runs_under_the_authors_preset():
    """Under ``--preset authors`` (their controller at 500 Hz, their sensors and plant options) the NMPC
    takes over from the DSVCS and tows within its constraints (checked on the results): at 21.2 s, once the
    DSVCS's law weight has stood at 1 with the tether taut for the warm-up (19.7 s before the preset held the
    radial PID while pulling)."""
    sc = config.load("C1", ["preset='authors'", "control='nmpc'"])
    res = scenarios.run(sc, duration=23.0)
    assert res.completed, res.status
    s = res.meta["solver"]
    assert s["handovers"] and s["handovers"][0][1] == "dsvcs->nmpc" and res.meta["preset"] == "authors"
    applied = np.array(s["per_period"]["applied"], bool)
    assert applied.sum() > 100
    assert handover.violations(res.columns, res.meta, Actuators().u1_max) == []


@SHARES_THE_PROBLEM
def test_the_cross_track_residual_is_the_signed_distance_to_the_path_line(problem):
    """The node's cross-track row: the predicted buoy 1 m left of a line along +x through the buoy's
    trim position gives W e / sqrt(1 + (e / scale)^2) + W tau de/dt (de/dt the buoy's y velocity),
    its sign flips to the right, and it is zero when the line's direction is zero (no path)."""
    tr, ocp, q, refs, x_trim, _ = problem
    s = nmpc.Settings(cross_track_scale=2.0, cross_track_tau=0.5, weights=nmpc.Weights(cross_track=3.0))
    o = nmpc.OCP(tr.plant, s)
    assert nmpc.RESIDUALS[4:6] == ("position", "cross_track")
    i_row = 6                                           # after u_b, varphi, z_u, psi_u and position's x, y
    ix, iy, ivy = (o.names.index(n) for n in ("x_b", "y_b", "y_b_d"))
    v = np.r_[tr.u, 0.0]
    for side in (1.0, -1.0):
        x = x_trim.copy()
        ref = np.r_[refs[:, 0], 0.0, 0.0]
        ref[3], ref[4], ref[5], ref[6] = x[ix] - 7.0, x[iy] - side, 1.0, 0.0
        y = np.asarray(o.node(x, v, 0.0, ref, q)[1]).ravel()
        expect = 3.0 * (side / np.sqrt(1 + 0.25) + 0.5 * x[ivy])
        assert y[i_row] == pytest.approx(expect, rel=1e-12)
        ref[5] = 0.0
        assert np.asarray(o.node(x, v, 0.0, ref, q)[1]).ravel()[i_row] == 0.0


@pytest.mark.slow
def test_the_nmpc_follows_the_survey_path_over_a_leg_and_a_turn():
    """S1_survey (current 1 m/s across the legs) with the NMPC to t = 140 s: the lead-in, the first
    leg, the turn and the start of the second leg. The results show the cross-track RMS on the legs
    within the issue's 2 m, the NMPC in charge from its one hand-over on and within its constraints."""
    res = scenarios.run(config.load("S1_survey", ["control='nmpc'"]), duration=140.0)
    assert res.completed, res.status
    p, s = res.meta["path"], res.meta["solver"]
    legs, t = np.array(p["log"]["leg"], bool), np.array(p["log"]["t"])
    assert legs.sum() * (t[1] - t[0]) > 50.0            # the first leg (100 m at 2 m/s) counted
    assert p["cross_track_rms_legs"] <= 2.0, p["cross_track_rms_legs"]
    assert [k for _, k in s["handovers"]] == ["dsvcs->nmpc"]
    assert handover.violations(res.columns, res.meta, Actuators().u1_max) == []


@SHARES_THE_PROBLEM
def test_the_immersion_row_with_its_own_slack(problem):
    """``immersion_slack`` > 0: the immersion row (32) is (Upsilon_im - immersion_min v_f) / v_f
    (v_f = m_b / rho_w, the floating volume, Upsilon_im from the plant's own aux) relaxed by a second
    slack only, the other rows by the first only; off (0), one slack relaxes every row and the row is
    in m^3. The condensed QP's Hessian carries each slack's own weight on its diagonal."""
    tr, ocp, q, refs, x_trim, _ = problem
    pl = tr.plant
    v_f = pl.params["m_b"] / pl.params["rho_w"]
    ups = pl.aux(tr.plant_state(), 0.0)["Upsilon_im"][0]
    i_im = nmpc.SOFT.index("immersion")
    o = nmpc.OCP(pl, nmpc.Settings(immersion_slack=700.0))
    assert (ocp.ns, o.ns) == (1, 2)
    ref = np.r_[refs[:, 0], 0.0, 0.0]
    for sl in ([0.0, 0.0], [0.3, 0.0], [0.0, 0.3]):
        h = np.asarray(o.node(x_trim, np.r_[tr.u, sl], 0.0, ref, q)[0]).ravel()
        assert h[i_im] == pytest.approx((ups - 0.2 * v_f) / v_f + sl[1], rel=1e-12)
        h0 = np.asarray(o.node(x_trim, np.r_[tr.u, 0.0, 0.0], 0.0, ref, q)[0]).ravel()
        others = np.arange(len(nmpc.SOFT)) != i_im
        np.testing.assert_allclose(h[others], h0[others] + sl[0], rtol=1e-12, atol=1e-12)
    h1 = np.asarray(ocp.node(x_trim, np.r_[tr.u, 0.3], 0.0, ref, q)[0]).ravel()
    assert h1[i_im] == pytest.approx(ups - 0.2 * v_f + 0.3, rel=1e-12)
    rti = nmpc.RTI(o, 0.02)
    rti.w = o.guess(x_trim, tr.u)
    H = rti.linearise(x_trim, 0.0, refs, q)[0][0]
    d = np.diag(H)
    assert d[o.nu] >= o.s.weights.slack and d[o.nu + 1] >= 700.0
    assert d[o.nu] < 700.0


@pytest.mark.slow
def test_the_nmpc_keeps_e3s_buoy_wet_in_the_turns():
    """E3 (S1 turning in two short waves) to t = 140 s, past the crest where the NMPC with the shared
    slack (``immersion_slack = 0``) lifted the buoy out of the water at 136.2 s: with the scenario's
    own immersion slack the results show one hand-over, a taut tether, a wet buoy and every bound kept."""
    res = scenarios.run(config.load("E3", ["control='nmpc'"]), duration=140.0)
    assert res.completed, res.status
    s = res.meta["solver"]
    assert s["settings"]["immersion_slack"] == 100.0
    assert [k for _, k in s["handovers"]] == ["dsvcs->nmpc"]
    assert handover.violations(res.columns, res.meta, Actuators().u1_max) == []
    after = res.columns["t"] >= s["handovers"][0][0]
    assert res.columns["immersed_volume"][after].min() > 0 and res.columns["T"][after].min() > 0


@pytest.mark.slow
def test_the_nmpc_keeps_e5s_buoy_wet_and_its_tether_taut_through_the_crests():
    """E5 (S1 turning in waves of 0.305 m and 0.6 m) to t = 97 s: past the crest at 92.3 s where the NMPC on the
    DSVCS's altitude reference lifted the buoy out of the water, the trough at 93.7 s where with the immersion's own
    slack alone it lost the tether, and the crest at 94.6 s. With the scenario's settings (the UAV 4 m under z_u_bar,
    brought in over 3 s from the hand-over, the immersion's own slack, 2 deg of tilt margin) the results show one
    hand-over, a taut tether, a wet buoy and every bound kept (the tilt checked against tilt_max itself, not the
    margin)."""
    res = scenarios.run(config.load("E5", ["control='nmpc'"]), duration=97.0)
    assert res.completed, res.status
    s = res.meta["solver"]
    assert (s["settings"]["z_u_offset"], s["settings"]["z_u_offset_ramp"], s["settings"]["tilt_margin"]) == (-4.0, 3.0, 0.035)
    assert [k for _, k in s["handovers"]] == ["dsvcs->nmpc"]
    assert handover.violations(res.columns, res.meta, Actuators().u1_max) == []
    after = res.columns["t"] >= s["handovers"][0][0]
    assert res.columns["immersed_volume"][after].min() > 0 and res.columns["T"][after].min() > 0


@SHARES_THE_PROBLEM
def test_the_tilt_margin_and_the_altitude_offset(problem):
    """``tilt_margin``: the OCP's four tilt rows are tilt_max - margin -+ phi_u, -+ theta_u (margin 0: at tilt_max);
    ``z_u_offset``: the NMPC's z_u reference at every node is the DSVCS's z_u_bar plus the offset, the other
    references unchanged."""
    tr, ocp, q, refs, x_trim, _ = problem
    o = nmpc.OCP(tr.plant, nmpc.Settings(tilt_margin=0.1))
    ref = np.r_[refs[:, 0], 0.0, 0.0]
    v = np.r_[tr.u, 0.0]
    phi, theta = (x_trim[ocp.names.index(n)] for n in ("phi_u", "theta_u"))
    i = nmpc.SOFT.index("tilt")
    for oc, b in ((ocp, np.pi / 4), (o, np.pi / 4 - 0.1)):
        h = np.asarray(oc.node(x_trim, v, 0.0, ref, q)[0]).ravel()
        np.testing.assert_allclose(h[i:i + 4], [b - phi, b + phi, b - theta, b + theta], rtol=1e-12)
    plant, dsvcs, _, hover, _ = scenarios.setup(config.load("C1", ["control='nmpc'"]), duration=30.0)
    r0 = handover.NMPCController(dsvcs, nmpc.Settings(), u_a0=hover).refs(25.0)
    r1 = handover.NMPCController(dsvcs, nmpc.Settings(z_u_offset=-4.0), u_a0=hover).refs(25.0)
    k = np.round((25.0 + ocp.h * np.arange(ocp.s.N + 1)) / dsvcs.dt).astype(int)
    np.testing.assert_allclose(r0[2], np.asarray(dsvcs.refs["z_u_ref"])[k], rtol=1e-12)
    np.testing.assert_allclose(r1[2], r0[2] - 4.0, rtol=1e-12)
    np.testing.assert_array_equal(np.delete(r1, 2, axis=0), np.delete(r0, 2, axis=0))
    ramped = handover.NMPCController(dsvcs, nmpc.Settings(z_u_offset=-4.0, z_u_offset_ramp=4.0), u_a0=hover)
    np.testing.assert_array_equal(ramped.refs(25.0), r0)            # in the shadow, before the hand-over: none
    ramped.t_handover = 24.0                                       # 1 s after the hand-over, a 4 s smoothstep
    tk = 25.0 + ocp.h * np.arange(ocp.s.N + 1)
    share = np.clip((tk - 24.0) / 4.0, 0, 1)
    np.testing.assert_allclose(ramped.refs(25.0)[2], r0[2] - 4.0 * share ** 2 * (3 - 2 * share), rtol=1e-12)
    ramped.t_handover = 10.0                                       # long after it: the whole offset
    np.testing.assert_allclose(ramped.refs(25.0), r1, rtol=1e-12)
