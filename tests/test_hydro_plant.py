"""The plant option hydro = "bem" (issue 27): Cummins' radiation memory in the generated plant
(``derivation.radiation``, ``model.radiation_memory``), checked against the BEM table's own prediction, against the
derivation's mass matrix, and through both engines."""
from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from tethered_uav.errors import ConfigError
from tethered_uav.hydro import radiation, tables
from tethered_uav.model import radiation_memory as memory
from tethered_uav.model.generated import load
from tethered_uav.scenarios import config
from tethered_uav.scenarios import run as scenarios
from tethered_uav.sim.plant import Plant

ORDER = load().manifest["radiation"]["order"]


def _decay(plant: Plant, lift: float = 0.01, t_end: float = 6.0) -> tuple[float, float]:
    """The buoy released ``lift`` above its floating height, the tether slack and the UAV hovering straight
    above it: the heave's period and damping ratio over its 2nd to 5th peaks."""
    l = plant.params["l"]
    x = plant.state(alpha=np.pi / 2, r=l - 1.0)
    z_eq = plant.floating_z_b(x)
    x[plant.names.index("z_b")] = z_eq + lift
    hover = np.array([plant.params["m_u"] * plant.params["g"], 0.0, 0.0, 0.0])
    res = plant.run(x, lambda t, x, taut: hover, t_end, control_dt=plant.dt, u_a0=hover)
    assert res.status == "completed" and not any(res.taut)
    t, z = np.array(res.t), res.state("z_b") - z_eq
    peaks = np.flatnonzero((z[1:-1] > z[:-2]) & (z[1:-1] >= z[2:]) & (z[1:-1] > 0)) + 1
    use = peaks[1:5]
    period = float(np.mean(np.diff(t[use])))
    sigma = -np.polyfit(t[use], np.log(z[use]), 1)[0]
    return period, sigma / np.hypot(sigma, 2 * np.pi / period)


@pytest.mark.parametrize("system", ["table1", "S1"])
def test_free_heave_decay_through_the_plant_against_the_bem_prediction(system):
    """hydro = "bem": period and damping ratio within 5 % of those predicted from A33(ω), B33(ω) and C33 alone
    (found: Table 1 0.741 s, 0.132 against 0.747 s, 0.138; S1 0.798 s, 0.117 against 0.805 s, 0.117)."""
    period, zeta = _decay(Plant(system=system, hydro="bem"))
    p = tables.heave_pole(tables.load(system))
    assert period == pytest.approx(2 * np.pi / p.imag, rel=0.05)
    assert zeta == pytest.approx(-p.real / abs(p), rel=0.05)


def test_free_heave_decay_of_the_table1_plant_is_its_damped_oscillator():
    """hydro = "table1": (m_b + a33) z̈ + b33 ż + ρ g l_b h_b z = 0 (Table 1: ζ = 0.062, where the BEM's is
    0.138): the run's period and damping ratio within 2 % of the oscillator's (the viscous drag (20) adds
    little at 1 cm)."""
    plant = Plant()
    P = plant.params
    m, k = P["m_b"] + P["a33"], P["rho_w"] * P["g"] * P["l_b"] * P["h_b"]
    zeta0 = P["b33"] / (2 * np.sqrt(k * m))
    period, zeta = _decay(plant)
    assert period == pytest.approx(2 * np.pi / (np.sqrt(k / m) * np.sqrt(1 - zeta0 ** 2)), rel=0.02)
    assert zeta == pytest.approx(zeta0, rel=0.02)


def test_memory_forces_enter_as_the_generalized_forces_of_body_frame_forces():
    """rate_slack_bem at a random slack state on a still, flat sea, with fits whose C reads each mode's first
    state (so F_r = -W C xi is known) and random A, B: the memory's rate is A xi + B nu, nu the body-frame
    velocity and yaw rate, and M times the change of the accelerations that F_r makes is its generalized
    force R_z(psi_b) F_1-2, F_3 on the buoy's position and F_6 on psi_b (M the Hessian of the generated
    kinetic energy)."""
    m = load()
    plant = Plant(hydro="bem")
    names, n = plant.names, plant.n
    rng = np.random.default_rng(3)
    p = m.param_vector(plant.hydro_params)
    env = np.zeros(len(plant.env_at(0.0)))      # no waves, current or wind
    x = plant.state(x_b=1.0, y_b=-2.0, alpha=0.7, varphi=0.4, r=plant.params["l"] - 0.5, psi_b=0.6, psi_u=0.2)
    x[n:] = rng.normal(scale=0.3, size=n)
    x[names.index("z_b")] = plant.floating_z_b(x)
    rad, xi, F = [], np.zeros(len(radiation.MODES) * ORDER), rng.normal(scale=5.0, size=4)
    A_all, B_all = [], []
    for j in range(len(radiation.MODES)):
        A, B, C = rng.normal(size=(ORDER, ORDER)), rng.normal(size=ORDER), np.eye(ORDER)[0]
        rad += [A.ravel(order="F"), B, C]
        A_all.append(A), B_all.append(B)
        xi[j * ORDER:(j + 1) * ORDER] = rng.normal(size=ORDER)
        xi[j * ORDER] = -F[j]
    rad = np.concatenate(rad)
    f = m.casadi("rate_slack_bem")
    u_c, act = np.array([20.0, 0.1, -0.1, 0.05]), plant.act

    def rate(xi_):
        z = np.concatenate([x, np.zeros(4), xi_])
        return np.asarray(f(z, u_c, p, 0.0, env, act, rad)).ravel()

    with_F = rate(xi)
    no_F = xi.copy()
    no_F[::ORDER] = 0.0
    without = rate(no_F)
    psi, v = x[names.index("psi_b")], x[n:n + 3]
    Rz = np.array([[np.cos(psi), -np.sin(psi)], [np.sin(psi), np.cos(psi)]])
    nu = np.array([*(Rz.T @ v[:2]), v[2], x[n + names.index("psi_b")]])
    for j in range(len(radiation.MODES)):
        s = xi[j * ORDER:(j + 1) * ORDER]
        got = with_F[2 * n + 4 + j * ORDER:2 * n + 4 + (j + 1) * ORDER]
        np.testing.assert_allclose(got, A_all[j] @ s + B_all[j] * nu[j], rtol=1e-12, atol=1e-12)
    xs = ca.MX.sym("x", 2 * n)
    K = m.casadi("energy")(xs, p, 0.0, env)[0]
    M = np.asarray(ca.Function("M", [xs], [ca.hessian(K, xs)[0][n:, n:]])(x))
    Q = np.zeros(n)
    Q[[names.index(k) for k in ("x_b", "y_b", "z_b", "psi_b")]] = [*(Rz @ F[:2]), F[2], F[3]]
    np.testing.assert_allclose(M @ (with_F[n:2 * n] - without[n:2 * n]), Q, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("coupling", ["full", "paper"])
def test_without_memory_the_bem_steps_are_the_plant_steps(coupling):
    """step_taut_bem and step_slack_bem with every fit zero and xi = 0 reproduce step_taut, step_slack of the
    same parameters (b = 0 in both) to rounding, at random states in waves."""
    m = load()
    plant = Plant(coupling=coupling)
    sfx = plant.suffix
    rng = np.random.default_rng(5)
    p = m.param_vector({k: 0.0 for k in ("b11", "b22", "b33", "b66")})
    env = m.env_vector(plant.env.waves, 0.4, 0.3, (1.0, -0.5))
    env[0], env[m.n_waves] = 0.5, 2 * np.pi / 5.7
    act, h = plant.act, 0.002
    zero = np.zeros(len(radiation.MODES) * ORDER)
    rad = np.zeros(len(radiation.MODES) * (ORDER ** 2 + 2 * ORDER))
    for mode in ("taut", "slack"):
        for _ in range(3):
            x = plant.state(alpha=0.8, varphi=0.3, r=plant.params["l"] - (mode == "slack") * 0.3)
            x[plant.n:] = rng.normal(scale=0.2, size=plant.n)
            if mode == "taut":
                x[plant.names.index("r_d")] = 0.0
            z = np.concatenate([x, [25.0, 0.1, 0.0, -0.1]])
            u_c = np.array([30.0, 0.2, -0.1, 0.0])
            a = m.casadi(f"step_{mode}{sfx}")(z, u_c, p, 1.3, env, h, act)
            b = m.casadi(f"step_{mode}{sfx}_bem")(np.concatenate([z, zero]), u_c, p, 1.3, env, h, act, rad)
            a, b = (np.asarray(v[0] if isinstance(v, (list, tuple)) else v).ravel() for v in (a, b))
            np.testing.assert_allclose(b[:z.size], a, rtol=1e-12, atol=1e-12)
            assert not b[z.size:].any()


def test_bem_packs_the_committed_fits_in_the_generated_layout():
    """memory.pack: each mode's A, B, C at its offset, zero-padded, the generated memory's order at least
    the largest fit's; overrides sets A(∞)'s diagonal as the added masses and the radiation damping to 0."""
    t = tables.load("table1")
    rad = memory.pack(t, ORDER)
    size = ORDER ** 2 + 2 * ORDER
    assert rad.size == len(radiation.MODES) * size and tuple(radiation.MODES) == tuple(load().manifest["radiation"]["modes"])
    for j, (i, fit) in enumerate(radiation.fits(t).items()):
        block = rad[j * size:(j + 1) * size]
        A = block[:ORDER ** 2].reshape(ORDER, ORDER, order="F")
        np.testing.assert_array_equal(A[:fit.order, :fit.order], fit.A)
        assert not A[fit.order:].any() and not A[:, fit.order:].any()
        np.testing.assert_array_equal(block[ORDER ** 2:ORDER ** 2 + fit.order], fit.B.ravel())
        np.testing.assert_array_equal(block[ORDER ** 2 + ORDER:ORDER ** 2 + ORDER + fit.order], fit.C.ravel())
    over = memory.overrides(t, "table1", Plant().params)
    assert over["a33"] == t["A_inf"][2, 2] and over["a66"] == t["A_inf"][5, 5] and over["b33"] == 0.0


def test_c2_with_bem_agrees_between_the_compiled_and_the_stepped_engine():
    """C2 (waves, current, gust) for 15 s with hydro = "bem": the compiled closed loop and the Python-stepped
    plant give the same states to rounding; the results record the option and its values, the controller
    keeps the scenario's parameters."""
    sc = config.load("C2", ["hydro=bem"])
    run = scenarios.simulate_compiled(sc, seed=0, duration=15.0)
    plant, ctl, res = scenarios.simulate(sc, seed=0, duration=15.0)
    assert run.status == res.status == "completed"
    X = np.array(res.x[:len(ctl.rows)])
    assert np.max(np.abs(run.rows["x"] - X) / np.maximum(np.abs(X), 1.0)) < 1e-10
    assert plant.params["a33"] == Plant().params["a33"] != plant.hydro_params["a33"]
    tab = scenarios.simulate_compiled("C2", seed=0, duration=15.0).rows["x"]
    assert np.max(np.abs(tab[:, plant.names.index("z_b")] - X[:, plant.names.index("z_b")])) > 1e-3   # it changes the run


# on the command line: test_cli.py's bad input, a hull other than the table's among it
@pytest.mark.parametrize(("sets", "message"), [
    (["hydro=strip"], "hydro 'strip' is unknown (known: table1, bem)"),
    (["hydro=bem", "tether.model=lumped"], "tether.model = 'lumped' takes hydro = 'table1'"),
])
def test_bad_hydro_options_are_one_clear_line(sets, message):
    with pytest.raises(ConfigError, match=message.replace("(", r"\(").replace(")", r"\)")):
        config.load("C2", sets)
