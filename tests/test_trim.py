"""Trim and linearisation (tethered_uav.trim) against truths computed here.

The steady-state balances are written out from the paper's laws and MODEL.md (the ITTC-1957
skin friction of (20), Archimedes, the UAV drag (29), the rotation (1), the spherical frame (4)),
not taken from the generated model; A is checked by finite differences of the compiled f_taut and
by the plant's own nonlinear RK4 run from a perturbed trim.
"""
from __future__ import annotations

import numpy as np
import pytest
from formulas import R1, skin_friction_factor
from scipy.linalg import expm

from tethered_uav import cli
from tethered_uav.model.parameters import parameters
from tethered_uav.sim.trim import trim

P = parameters("S1")
G = P["g"]
ALPHA = np.radians(45.0)
CASES = {"current": (1.0, np.pi), "calm": (0.0, 0.0), "cross": (0.8, 2.0)}


@pytest.fixture(scope="module", params=list(CASES))
def tr(request):
    varphi = 0.7 if request.param == "cross" else 0.0
    return trim(3.0, ALPHA, varphi, "S1", current=CASES[request.param], coupling="paper")


@pytest.fixture(scope="module")
def full():
    return trim(3.0, ALPHA, 0.0, "S1", current=CASES["current"], coupling="full")


def e_r(alpha, varphi):
    """(4): the tether direction from the buoy to the UAV."""
    return np.array([np.cos(alpha) * np.cos(varphi), np.cos(alpha) * np.sin(varphi), np.sin(alpha)])


def surge_damping(u_r: float, h_im: float) -> float:
    """D'_b,11 of (19)-(20): ITTC-1957 skin friction as MODEL.md documents it, plus b11."""
    return skin_friction_factor(u_r, h_im, P) * abs(u_r) + P["b11"]


def f_taut(tr, x, u):
    """The compiled generated right-hand side (not the serialized graph the solver used)."""
    xdot, T = tr.plant.model["f_taut" + tr.plant.suffix](x, u, tr.plant.p, 0.0, tr.plant._env0)
    return np.asarray(xdot).ravel(), float(T)


def test_fresh_evaluation_has_zero_accelerations_and_the_requested_motion(tr):
    xdot, T = f_taut(tr, tr.x, tr.u)
    assert np.max(np.abs(xdot[9:])) < 1e-9
    assert T == pytest.approx(tr.T, rel=1e-12) and T > 0                                    # (30)
    aux = tr.plant.aux(tr.plant_state(), 0.0)
    assert aux["uv_b"][0] == pytest.approx(3.0, abs=1e-12)                                  # surge over ground
    assert (tr.value("alpha"), tr.value("psi_u")) == (ALPHA, tr.varphi)                     # (47)
    for k in ("z_b_d", "alpha_d", "varphi_d", "phi_u_d", "theta_u_d", "psi_u_d", "psi_b_d"):
        assert tr.value(k) == 0.0
    assert aux["Upsilon_im"][0] > 0                                                         # (32)


def test_plant_holds_the_trim_for_one_second(tr):
    """The plant's compiled RK4 with motor lag, started at the trim with its input: only x_b, y_b move."""
    x0 = tr.plant_state()
    xs = tr.plant.rollout(x0, tr.u, 500)
    drift = x0.copy()
    drift[:2] += 1.0 * x0[tr.plant.names.index("x_b_d"):][:2]
    assert np.max(np.abs(xs[-1] - drift)) < 1e-9


def test_surge_and_heave_balance_the_tether(tr):
    """Horizontal: T cos(alpha) cos(varphi - psi_b) = D'_b,11(u_r) u_r with u_r = u_b - U_1 cos(psi_1 - psi_b),
    the ITTC drag written out here; the generated D'_b,11 (tension_estimate) and the surge case of (66) agree.
    Vertical: rho_w g Upsilon_im + T sin(alpha) = m_b g (Archimedes)."""
    U_1, psi_1 = tr.current
    psi_b = tr.value("psi_b")
    u_r = 3.0 - U_1 * np.cos(psi_1 - psi_b)
    aux = tr.plant.aux(tr.plant_state(), 0.0)
    h_im = aux["Upsilon_im"][0] / (P["l_b"] * P["h_b"])
    pull = tr.T * np.cos(ALPHA) * np.cos(tr.varphi - psi_b)
    assert u_r == pytest.approx(tr.u_r, rel=1e-12)
    assert pull == pytest.approx(surge_damping(u_r, h_im) * u_r, rel=1e-9)
    X1 = [P["l"], ALPHA, tr.varphi]
    Xi_u = [tr.value("phi_u"), tr.value("theta_u"), tr.value("psi_u")]
    T66, D11 = tr.plant.model["tension_estimate"](X1, psi_b, Xi_u, u_r, 0.0, 0.0, tr.u[0], h_im, tr.plant.p)
    assert float(D11) == pytest.approx(surge_damping(u_r, h_im), rel=1e-12)
    assert float(np.asarray(T66).ravel()[0]) == pytest.approx(tr.T, rel=1e-9)
    assert P["rho_w"] * G * aux["Upsilon_im"][0] + tr.T * np.sin(ALPHA) == pytest.approx(P["m_b"] * G, rel=1e-12)


def test_uav_thrust_balances_weight_tether_and_drag(tr):
    """u1 R_1,u e_3 - T e_r + F_drag = m_u g e_z with F_drag = -R diag(D_u,i) R^T v_u, D_u,i of (29); the
    vertical row is u1 (body z . e_z) = m_u g + T sin(alpha) - F_drag,z."""
    Xi_u = [tr.value("phi_u"), tr.value("theta_u"), tr.value("psi_u")]
    R = R1(*Xi_u)
    assert R[:, 2] == pytest.approx(np.asarray(tr.plant.model["body_z_axis"](Xi_u)).ravel(), abs=1e-14)
    v_u = np.array([tr.value("x_b_d"), tr.value("y_b_d"), 0.0])                             # rides with the buoy
    assert tr.plant.aux(tr.plant_state(), 0.0)["v_u"] == pytest.approx(v_u, abs=1e-12)
    v_body = R.T @ v_u                                                                      # no wind
    D = np.array([P[f"C_u{i}"] * P[f"A_u{i}"] * 0.5 * P["rho_a"] * abs(v_body[i - 1]) for i in (1, 2, 3)])
    drag = -R @ (D * v_body)
    thrust = tr.u[0] * R[:, 2]
    net = thrust - tr.T * e_r(ALPHA, tr.varphi) + drag - [0, 0, P["m_u"] * G]
    tol = 1e-9 * tr.u[0]
    assert np.max(np.abs(net)) < tol
    assert thrust[2] == pytest.approx(P["m_u"] * G + tr.T * np.sin(ALPHA) - drag[2], rel=1e-12)
    assert np.linalg.norm(drag) > 1e6 * tol                                                 # resolved: ~0.1 N


def _check_against_differences(t):
    for M, arg in ((t.A, 0), (t.B, 1)):
        point = [t.x, t.u]
        fd = np.zeros_like(M)
        for j in range(M.shape[1]):
            h = 1e-6 * max(1.0, abs(point[arg][j]))
            plus, minus = [p.copy() for p in point], [p.copy() for p in point]
            plus[arg][j] += h
            minus[arg][j] -= h
            fd[:, j] = (f_taut(t, *plus)[0] - f_taut(t, *minus)[0]) / (2 * h)
        assert np.max(np.abs(M - fd)) < 1e-6 * max(1.0, np.max(np.abs(M)))


def test_A_and_B_match_central_differences(tr):
    """Paper coupling: A, B by CasADi AD of the generated f_taut_paper."""
    _check_against_differences(tr)


def test_generated_jacobian_matches_central_differences(full):
    """Full coupling: A, B from the generated jac_f_taut."""
    _check_against_differences(full)


def _deviation(t, dx, n_steps):
    """Nonlinear plant run from trim + dx minus the run from the trim (same RK4, same held input)."""
    x0 = t.plant_state()
    taut = [t.plant.names.index(k) for k in t.names]
    y0 = x0.copy()
    y0[taut] += dx
    return (t.plant.rollout(y0, t.u, n_steps) - t.plant.rollout(x0, t.u, n_steps))[:, taut]


def test_linear_response_matches_the_nonlinear_plant(tr):
    """From a perturbation of size eps in heave, elevation, azimuth, buoy yaw and surge, 2 s of the plant's
    nonlinear RK4 (every mode but the slow ones goes through more than a period) against exp(A t) dx. The
    difference is second order (the drag terms are quadratic): about 5e-5 of the response at eps = 1e-4, so
    the bound 1e-3 leaves a margin of 20, and it grows 4x when eps doubles (a wrong A would leave a
    first-order difference, growing 2x). The response itself is far from constant, and A with the yaw
    stiffness 2% off misses the bound by a factor above 3."""
    names = tr.names
    direction = np.zeros(len(names))
    for k, v in (("z_b", 1.0), ("alpha", 1.0), ("varphi", 1.0), ("psi_b", 1.0), ("x_b_d", 3.0)):
        direction[names.index(k)] = v
    n, h = 1000, tr.plant.dt
    times = h * np.arange(1, n + 1)
    errors = []
    for eps in (1e-4, 2e-4):
        dx = eps * direction
        nonlinear = _deviation(tr, dx, n)
        step = expm(tr.A * h)
        linear = np.empty_like(nonlinear)
        y = dx
        for k in range(n):
            y = step @ y
            linear[k] = y
        scale = np.max(np.abs(nonlinear))
        errors.append(np.max(np.abs(nonlinear - linear)))
        assert errors[-1] < 1e-3 * scale
    assert 3.5 < errors[1] / errors[0] < 4.5
    assert np.max(np.abs(nonlinear - dx)) > 0.5 * scale
    bad = tr.A.copy()
    i, j = names.index("psi_b_d"), names.index("psi_b")
    bad[i, j] *= 1.02
    wrong = np.array([expm(bad * s) @ dx for s in times[49::50]])
    assert np.max(np.abs(nonlinear[49::50] - wrong)) > 3e-3 * scale


def test_modes_cyclic_zeros_and_the_weathervane_frequency(tr, full):
    """x_b, y_b are cyclic; the UAV attitude with the torques held is a double integrator; the buoy's
    yaw under the tether's pull at r_GH,b is an oscillator with omega^2 ~ x_GH,b T cos(alpha) / (J_b,zz + a66)
    (the sway coupling shifts it a little: within 1%). The heave mode is the fastest decaying oscillation.
    The full coupling's Munk moment makes the aligned buoy yaw-unstable (MODEL.md)."""
    z = tr.zero
    assert z.cyclic == ("x_b", "y_b") and z.free == ("phi_u", "theta_u", "psi_u")
    assert set(z.neutral[0]) == {"varphi", "psi_b"} and len(z.neutral) == 1   # turning the formation about z
    assert z.count == z.explained == 9
    assert full.zero.neutral == () and full.zero.count == full.zero.explained == 8   # the Munk moment resists
    yaw = [m for m in tr.modes if m.states[0] == "psi_b" and np.isfinite(m.period) and m.omega_n > 1.0]
    assert len(yaw) == 1
    omega = np.sqrt(P["x_GH_b"] * tr.T * np.cos(ALPHA) / (P["J_b_zz"] + P["a66"]))
    assert yaw[0].omega_n == pytest.approx(omega, rel=0.01)
    assert yaw[0].period == pytest.approx(2 * np.pi / yaw[0].eigenvalue.imag)
    heave = [m for m in tr.modes if m.states == ("z_b",)]
    assert len(heave) == 1 and 0.03 < heave[0].zeta < 0.1
    assert all(m.eigenvalue.real <= 0 for m in tr.modes)
    assert any(m.kind == "unstable" and m.states[0] == "psi_b" for m in full.modes)
    assert "zero eigenvalues" in tr.report() and "unstable" in full.report()


def test_bad_trims_raise_clear_errors():
    with pytest.raises(ValueError, match=r"\(30\)"):
        trim(0.5, ALPHA, 0.0, current=(1.0, 0.0))          # slower than the current: the tether would push
    with pytest.raises(ValueError, match="alpha = 95 deg"):
        trim(3.0, np.radians(95), 0.0)
    with pytest.raises(ValueError, match=r"did not converge .*\(31\)"):
        trim(30.0, ALPHA, 0.0)                             # the tension to overcome the drag would lift the buoy
    with pytest.raises(ValueError, match="sideslip"):
        trim(3.0, ALPHA, 0.0, params={"y_GH_b": 0.05})     # hinge off the axis: pulled across its heading


def test_cli_prints_the_report(capsys):
    argv = ["trim", "--u-b", "3", "--alpha", "45", "--varphi", "0", "--system", "S1", "--current", "1.0", "3.14159"]
    assert cli.main(argv) == 0
    out = capsys.readouterr().out
    assert "tension T = 16.67" in out and "u_r = 4.0000 m/s" in out and "modes of A" in out


@pytest.mark.parametrize("alpha, message", [("95", "argument --alpha: expected a finite number of deg in (0, 90)"),
                                            ("89.9", "did not converge")])
def test_cli_bad_input_gives_one_line_and_exit_2(alpha, message, capfd):
    """capfd: CasADi's own warnings (printed from C++) would show here too."""
    try:
        code = cli.main(["trim", "--u-b", "3", "--alpha", alpha])
    except SystemExit as exit_:            # argparse's range check
        code = exit_.code
    assert code == 2
    out, err = capfd.readouterr()
    assert out == "" and len(err.strip().splitlines()) == 1 and message in err


def test_cli_set_overrides_a_parameter_and_rejects_other_tables(capsys):
    """--set parameters.m_b=16 trims the S1 buoy mass on Table 1: the same trim as --system S1
    with its own tether length, other tables are refused."""
    base = ["trim", "--u-b", "3", "--alpha", "45"]
    assert cli.main(base + ["--set", "parameters.m_b=16", "--set", "parameters.l=10"]) == 0
    with_set = capsys.readouterr().out
    assert cli.main(base + ["--system", "S1"]) == 0
    s1 = capsys.readouterr().out
    assert "system table1" in with_set and "system S1" in s1
    assert with_set.splitlines()[1:] == s1.splitlines()[1:]            # all but the label line
    assert cli.main(base + ["--set", "parameters.m_b=14"]) == 0
    assert capsys.readouterr().out != with_set
    assert cli.main(base + ["--set", "schedule.u_b_setpoint=2"]) == 2
    assert "only parameters.NAME=VALUE" in capsys.readouterr().err
    assert cli.main(base + ["--set", "parameters.mb=16"]) == 2
    assert "did you mean" in capsys.readouterr().err
