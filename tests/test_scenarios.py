"""The shipped scenario files say what Sections 4.2 and 4.4 of the paper say, and the Python API
runs them like the command line does."""
from __future__ import annotations

import json
from math import pi

import numpy as np
import pytest

import tethered_uav as tu
from tethered_uav.model.parameters import SYSTEMS
from tethered_uav.scenarios import config

# Section 4.4, transcribed from the paper: (system, current (U, psi) or None, waves [(A, T, psi, sigma)])
PAPER_4_4 = {
    "E1": ("S1", None, []),
    "E2": ("S1", (1.0, -pi / 2), []),
    "E3": ("S1", (1.0, -pi / 2), [(0.135, 3.0, 0.0, 0.0), (0.305, 4.0, 0.0, 0.0)]),
    "E4": ("S1", (1.0, pi / 2), []),
    "E5": ("S1", (1.0, pi / 2), [(0.305, 4.0, 0.0, 0.0), (0.6, 5.0, 0.0, 0.0)]),
    "E6": ("S2", (1.0, 0.0), []),
    "E7": ("S2", (1.0, 0.0), [(1.65, 8.0, 0.0, 0.0)]),
}


@pytest.mark.parametrize("name", sorted(PAPER_4_4))
def test_extended_scenarios_are_section_4_4(name):
    system, current, waves = PAPER_4_4[name]
    sc = config.load(name)
    assert sc.system == system
    U, psi = current or (0.0, 0.0)
    assert (sc.env.U_1, sc.env.psi_1) == (U, psi) and sc.env.wind == (0.0, 0.0)
    assert list(zip(sc.env.waves.A, sc.env.waves.T, sc.env.waves.psi_w, sc.env.waves.sigma)) == waves
    s = sc.schedule
    assert s.u_b_setpoint == 3.0 and s.varphi_final == pytest.approx(6 * pi, abs=1e-15)
    assert s.varphi_rate > 0                      # a constant slope, not a step
    l = {**SYSTEMS[system]}["l"]
    assert s.r_pull == l                          # pulls at r = l of its own system


def test_systems_are_section_4_4():
    assert SYSTEMS["S1"] == {"l": 10.0, "m_b": 16.0} and SYSTEMS["S2"] == {"l": 15.0, "m_b": 16.0}


def test_c1_c2_are_section_4_2():
    for name in ("C1", "C2"):
        sc = config.load(name)
        assert (sc.env.U_1, sc.env.psi_1, sc.env.wind) == (1.0, pi, (-5.0, 0.0)) and sc.system == "table1"
        assert sc.schedule.u_b_setpoint == 5.0 and sc.schedule.varphi_final == pytest.approx(2 * pi, abs=1e-15)
    w = config.load("C2").env.waves
    assert (w.A, w.T, w.psi_w, w.sigma) == ((0.75,), (5.7,), (0.0,), (pi,))
    assert config.load("C1").env.waves.A == ()


def test_varphi_ramp_has_the_constant_slope_of_the_file():
    from tethered_uav.scenarios.run import setup
    s = setup(config.load("E1"), duration=1.0)[1].schedule
    p = s.p
    t = np.array([p.t_azimuth - 1, p.t_azimuth + 10, p.t_azimuth + 50, p.t_azimuth + 200])
    phi = [s.raw(x)["varphi_0"] for x in t]
    assert phi[0] == 0.0 and phi[1] == pytest.approx(10 * p.varphi_rate) and phi[2] == pytest.approx(50 * p.varphi_rate)
    assert phi[3] == pytest.approx(6 * pi)


def test_api_runs_a_scenario_with_overrides_and_writes_its_files(tmp_path):
    res = tu.run("C1", duration=1.0, set=["parameters.l=8", "seed=3"])
    assert res.completed and res.meta["seed"] == 3 and res.meta["parameters"]["l"] == 8.0
    assert len(res["t"]) == 50 and res["t"][-1] == pytest.approx(0.98)      # one row per 50 Hz step
    assert res["r"][0] == pytest.approx(3.5)
    csv_path, npz_path = res.to_csv(tmp_path / "run.csv"), res.to_npz(tmp_path / "run.npz")
    with np.load(npz_path) as z:
        np.testing.assert_array_equal(z["u_b"], res["u_b"])
        assert json.loads(str(z["meta"]))["scenario"] == "C1"
    back = np.genfromtxt(csv_path, delimiter=",", names=True)
    np.testing.assert_allclose(back["x_b"], res["x_b"], rtol=1e-5, atol=1e-5)
    res.save(tmp_path / "run")
    again = tu.RunResult.load(tmp_path / "run", "C1")
    assert again.meta == res.meta and set(again.columns) == set(res.columns)


def test_unknown_scenario_key_in_a_file_names_the_file_and_key(tmp_path):
    f = tmp_path / "mine.toml"
    f.write_text('name = "mine"\nduration = 5.0\n[environment]\ncurrent_speeed = 1.0\n')
    with pytest.raises(config.ConfigError, match=r"mine.toml: environment.current_speeed: unknown key .*current_speed"):
        config.load(f)


def test_compiled_and_stepped_engines_give_the_same_run():
    a = tu.run("C2", duration=15.0, seed=4, engine="compiled")
    b = tu.run("C2", duration=15.0, seed=4, engine="stepped")
    assert (a.meta["engine"], b.meta["engine"]) == ("compiled", "stepped")
    assert [s[1] for s in a.meta["switches"]] == [s[1] for s in b.meta["switches"]]
    np.testing.assert_allclose([s[0] for s in a.meta["switches"]], [s[0] for s in b.meta["switches"]], atol=1e-9)
    for k in a.columns:
        np.testing.assert_allclose(a[k], b[k], rtol=1e-9, atol=1e-9, err_msg=k)
    with pytest.raises(ValueError, match="unknown engine 'fast'"):
        tu.run("C1", duration=0.1, engine="fast")


def test_pull_altitude_is_45_deg_above_each_systems_floating_draft():
    """S1 floats at 0.045 m (m_b = 16 kg in l_b h_b = 0.2 m^2 of cross-section): z_u_pull = draft +
    l sin 45 deg unless the file gives it; C1 keeps the authors' recorded 5.01225 m."""
    from tethered_uav.scenarios.run import setup
    s1 = setup(config.load("E3"), duration=1.0)[1].schedule.p
    assert config.load("E3").schedule.z_u_pull is None
    assert s1.z_u_pull == pytest.approx(0.25 / 2 - 16.0 / (1000 * 0.8 * 0.25) + 10 * np.sin(pi / 4), abs=1e-12)
    assert setup(config.load("C1"), duration=1.0)[1].schedule.p.z_u_pull == 5.01225
