"""The buoy out of the water and back (MODEL.md, "Leaving the water"), against first principles:
free fall at g, hydrostatics (Archimedes' draft, the buoyancy potential in closed form), the
work-energy theorem (energy never above the start's), and momentum conservation at the slam,
with the momenta taken by finite differences of the generated kinetic energy."""
from __future__ import annotations

import numpy as np
import pytest

from tethered_uav.model.parameters import TABLE1
from tethered_uav.sim.plant import Plant

P = TABLE1
G = P["g"]
HOVER = np.array([P["m_u"] * G, 0.0, 0.0, 0.0])
Z_EQ = P["h_b"] / 2 - P["m_b"] / (P["rho_w"] * P["l_b"] * P["h_b"])     # hydrostatic draft


def hold(u):
    u = np.asarray(u, float)
    return lambda t, x, taut: u


def buoyancy_potential(h_im: np.ndarray) -> np.ndarray:
    """-int rho_w g Upsilon_im dz_b in still water, zero in the air: 1/2 rho_w g l_b h_b h_im^2 for
    0 <= h_im <= h_b (the drop stays in that range, checked)."""
    return 0.5 * P["rho_w"] * G * P["l_b"] * P["h_b"] * h_im ** 2


@pytest.fixture(scope="module")
def plant() -> Plant:
    return Plant()


@pytest.fixture(scope="module")
def drop(plant):
    """The buoy's bottom 0.5 m above calm water, at rest, the tether slack, the UAV hovering above;
    every plant step recorded."""
    x0 = plant.state(z_b=P["h_b"] / 2 + 0.5, alpha=1.2, r=3.0)
    return plant.run(x0, hold(HOVER), 20.0, control_dt=plant.dt, u_a0=HOVER)


def test_dropped_buoy_comes_to_rest_at_its_draft_without_gaining_energy(plant, drop):
    res = drop
    assert res.status == "completed" and not any(res.taut)
    z, zd = res.state("z_b"), res.state("z_b_d")
    h_im = res.series("Upsilon_im")[:, 0] / (P["l_b"] * P["h_b"])
    assert h_im.max() < P["h_b"]
    # free fall to the surface: v = sqrt(2 g 0.5) on arrival (the first wet sample is within a step of it)
    first_wet = int(np.argmax(h_im > 0))
    assert abs(-zd[first_wet - 1] - np.sqrt(2 * G * 0.5)) < G * plant.dt
    assert res.excursions["water_entries"] >= 1
    assert abs(z[-1] - Z_EQ) < 1e-3 * Z_EQ and abs(zd[-1]) < 1e-3
    E = np.array([plant.energy(x, t, wet) for x, t, wet in zip(res.x, res.t, res.wet)]) + buoyancy_potential(h_im)
    assert np.all(E <= E[0] + 1e-9 * abs(E[0]))
    # the rest state's energy: Archimedes' draft, nothing moving (the UAV has not moved)
    r_u = res.series("r_u")
    assert np.max(np.abs(r_u[-1] - r_u[0])) < 1e-6
    assert E[-1] < E[0] - 0.9 * P["m_b"] * G * 0.5


def test_the_slam_conserves_momentum_and_loses_kinetic_energy(plant):
    """At random states, taut and slack: M_1 v+ = M_0 v- with M_W v = dK_W/dv (central differences of
    the generated K, exact for a quadratic), K+ <= K-, and r_dot stays 0 when taut."""
    slam, energy = plant.model.fast["slam"], plant.model["energy"]
    n, rng = plant.n, np.random.default_rng(3)
    iw = list(plant.params).index("wet")

    def momentum(x, wet):
        p = plant.p.copy()
        p[iw] = wet
        out, h = np.zeros(n), 1e-3
        for i in range(n):
            up, dn = x.copy(), x.copy()
            up[n + i] += h
            dn[n + i] -= h
            out[i] = (float(energy(up, p, 0.0, plant.env_at(0.0))[0]) - float(energy(dn, p, 0.0, plant.env_at(0.0))[0])) / (2 * h)
        return out

    ir = plant.names.index("r")
    for k in range(6):
        taut = k % 2 == 0
        x = plant.state(z_b=rng.uniform(0.0, 0.1), alpha=rng.uniform(0.3, 1.3), varphi=rng.uniform(-3, 3),
                        psi_b=rng.uniform(-3, 3), psi_u=rng.uniform(-3, 3), theta_u=rng.uniform(-0.3, 0.3))
        x[n:] = rng.uniform(-2, 2, n)
        if taut:
            x[ir], x[n + ir] = P["l"], 0.0
        else:
            x[ir] = 0.7 * P["l"]
        xp = np.asarray(slam(x, plant.p, 0.0, plant.env_at(0.0), float(taut))[0]).ravel()
        assert np.array_equal(xp[:n], x[:n])
        p0, p1 = momentum(x, 0.0), momentum(xp, 1.0)
        free = [i for i in range(n) if not (taut and i == ir)]
        np.testing.assert_allclose(p1[free], p0[free], rtol=1e-7, atol=1e-7 * np.abs(p0).max())
        if taut:
            assert xp[n + ir] == 0.0
        assert plant.energy(xp, 0.0, True) <= plant.energy(x, 0.0, False)


@pytest.fixture(scope="module")
def lift(plant):
    """The UAV, 6 m above the floating buoy, rises at 12 m/s on a tether 0.5 m slack, its thrust off:
    the snap jerks the buoy out of the water, both fly on, the tether slack; from 0.5 s the UAV
    brakes to a hover (thrust m_u (g - 4 z_u_dot)). Every plant step recorded."""
    x0 = plant.state(z_b=Z_EQ, alpha=1.3, r=P["l"] - 0.5)
    x0[plant.n + plant.names.index("r")] = 12.0

    def ctrl(t, x, taut):
        return np.zeros(4) if t < 0.5 else np.array([P["m_u"] * (G - 4 * plant.aux(x, t)["v_u"][2]), 0, 0, 0])

    return plant.run(x0, ctrl, 10.0, control_dt=plant.dt, u_a0=np.zeros(4))


def test_buoy_lifted_clear_falls_at_g_re_enters_and_floats(plant, lift):
    """In the air with the tether slack the buoy's acceleration is -g exactly (no air drag on the
    buoy, MODEL.md); it re-enters and floats at Archimedes' draft."""
    res = lift
    assert res.status == "completed" and "slack->taut" in [s for _, s in res.switches]
    t, zd = np.array(res.t), res.state("z_b_d")
    ups = res.series("Upsilon_im")[:, 0]
    air = (ups <= 0) & ~np.array(res.taut)
    air[1:] &= air[:-1]                                  # both ends of each step slack and clear
    assert air.sum() > 100
    np.testing.assert_allclose(np.diff(zd)[air[1:]] / plant.dt, -G, rtol=1e-12)
    np.testing.assert_allclose(np.diff(res.state("x_b_d"))[air[1:]], 0.0, atol=1e-12)
    assert res.excursions["water_entries"] >= 1 and res.excursions["highest_clearance_m"] > 0.1
    assert abs(ups[-1] - P["m_b"] / P["rho_w"]) < 0.02 * P["m_b"] / P["rho_w"]
    assert abs(zd[-1]) < 0.02 and t[-1] == pytest.approx(10.0)


def test_authors_immersion_keeps_the_added_mass_in_the_air():
    """Their saturated immersion: a buoy at rest in the air starts to fall at m_b g/(m_b + a33)."""
    pl = Plant(immersion="authors")
    res = pl.run(pl.state(z_b=P["h_b"] / 2 + 0.5, alpha=1.2, r=3.0), hold(HOVER), 2 * pl.dt, control_dt=pl.dt,
                 u_a0=HOVER)
    a = res.state("z_b_d")[1] / pl.dt
    assert a == pytest.approx(-P["m_b"] * G / (P["m_b"] + P["a33"]), rel=1e-2)
    assert res.excursions["water_exits"] == 0 and not res.wet[0]


def test_every_exit_is_recorded(plant, lift):
    """The buoy leaves the water twice: the exits counted from the recorded trajectory (every step)
    equal the plant's record, and so do the airborne time and the highest clearance."""
    ups = lift.series("Upsilon_im")[:, 0]
    wet = ups > 0
    k = int(np.sum(wet[:-1] & ~wet[1:]))
    assert k == 2
    exc = lift.excursions
    assert exc["water_exits"] == k and len(exc["exit_times_s"]) == k
    exits = np.array(lift.t)[1:][wet[:-1] & ~wet[1:]]
    np.testing.assert_allclose(exc["exit_times_s"], exits, atol=1e-6)
    clear = lift.series("clearance")[:, 0]
    assert exc["airborne_time_s"] == pytest.approx(plant.dt * np.sum(~wet[:-1]), abs=1e-9)   # steps begun in the air
    assert exc["highest_clearance_m"] == pytest.approx(clear[1:][~wet[1:]].max(), abs=1e-12)
    assert np.array_equal(np.array(lift.wet), wet)


def test_strict_plant_stops_at_the_first_exit(lift):
    strict = Plant(strict=True)
    x0 = lift.x[0]
    res = strict.run(x0, hold(np.zeros(4)), 1.0, control_dt=strict.dt, u_a0=np.zeros(4))
    assert res.status.startswith("buoy lifted clear of the water")
    assert res.t[-1] == pytest.approx(lift.excursions["exit_times_s"][0], abs=1e-9)
    assert res.excursions["water_exits"] == 1


@pytest.mark.slow
@pytest.mark.parametrize("name", ["C1", "C2"])
def test_c1_c2_are_the_same_under_both_immersions_while_the_buoy_stays_wet(name):
    """C1 and C2 never lift the buoy clear: the wetted immersion (the default) and the authors'
    saturated one give the same run, column for column (the compiled loop, as every run)."""
    import tethered_uav as tu
    from tethered_uav.sim.columns import COLUMNS
    ours, theirs = tu.run(name), tu.run(name, set=["immersion=authors"])
    assert ours.meta["immersion"] == "wetted" and theirs.meta["immersion"] == "authors"
    for r in (ours, theirs):
        assert r.completed and r.meta["excursions"]["water_exits"] == 0 and r["airborne"].max() == 0
    for c in COLUMNS:
        np.testing.assert_array_equal(ours[c], theirs[c], err_msg=c)
