"""Presets (scenarios/presets.py) and the switches they set: the mechanism (one word, every value
recorded, each entry overridable), and for every switch a check that it does what it claims, against
an independent computation."""
from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
import sympy as sp

from tethered_uav import cli
from tethered_uav.control import laws as L
from tethered_uav.control.dsvcs import DSVCS
from tethered_uav.control.sensors import AUTHORS_RUN, SIGNALS, SensorSpec, draw
from tethered_uav.model.parameters import TABLE1, ParameterError, parameters
from tethered_uav.scenarios import config, presets
from tethered_uav.scenarios import run as R
from tethered_uav.sim.plant import Plant


def test_tuned_is_the_default_and_sets_todays_controller():
    """No preset named: ``tuned``, whose DSVCS equals one built with today's defaults."""
    sc = config.load("C1")
    assert sc.preset == presets.DEFAULT == "tuned" and sc.settings["plant"] == {}
    opts = presets.controller_options(sc.settings)
    assert opts["gains"] == L.TUNED and opts["dt"] == DSVCS.dt and opts["integrator_bounds"] is None
    _, ctl, *_ = R.setup(sc)
    fields = {f.name for f in dataclasses.fields(DSVCS) if f.name not in ("plant", "schedule", "rows", "sensors",
                                                                          "seed", "t_end")}
    today = DSVCS(ctl.plant, ctl.schedule, t_end=ctl.t_end)
    assert all(getattr(ctl, k) == getattr(today, k) for k in fields)
    assert ctl.sensors == SensorSpec()


def test_a_preset_is_one_word_in_a_file_an_override_or_the_api(tmp_path):
    text = (config.FILES / "C1.toml").read_text().replace('name = "C1"', 'name = "C1"\npreset = "authors"')
    (tmp_path / "c1.toml").write_text(text)
    for sc in (config.load(tmp_path / "c1.toml"), config.load("C1", ["preset=authors"])):
        assert sc.preset == "authors"
        assert sc.settings["plant"]["yaw_pitch_coupling"] == 1.0 and sc.settings["controller"]["rate_hz"] == 500.0
        assert sc.settings["sensors"]["model"] == "authors_chain"


def test_every_entry_of_a_preset_can_be_overridden_alone():
    sc = config.load("C1", ["preset=authors", "controller.heading_filter=true", "controller.rate_hz=250",
                            "controller.tension_estimate='uav'", "sensors.model=paper", "plant.yaw_pitch_coupling=0"])
    s = sc.settings
    assert s["controller"]["heading_filter"] is True and s["controller"]["rate_hz"] == 250.0
    assert s["controller"]["tension_estimate"] == "uav" and s["sensors"]["model"] == "paper"
    assert s["plant"]["yaw_pitch_coupling"] == 0.0 and s["plant"]["a22"] == 0.625      # the rest stays
    plant, ctl, *_ = R.setup(sc)
    assert ctl.dt == pytest.approx(1 / 250) and plant.params["a22"] == 0.625 and plant.params["yaw_pitch_coupling"] == 0
    assert ctl.sensors.model == "paper" and ctl.gains == L.AUTHORS


@pytest.mark.parametrize("sets, words", [
    (["preset=fast"], ["preset", "fast", "tuned"]),
    (["controller.heading_filtr=false"], ["controller.heading_filtr"]),
    (["controller.tension_estimate='guess'"], ["tension_estimate", "guess", "authors"]),
    (["controller.heading_filter=3"], ["heading_filter", "bool"]),
    (["sensors.model=perfect"], ["sensors.model", "authors_run"]),
    (["plant.a22=nan"], ["plant.a22"]),
])
def test_bad_preset_entries_give_one_line_naming_them(sets, words):
    with pytest.raises(config.ConfigError) as err:
        config.load("C1", sets)
    msg = str(err.value)
    assert "\n" not in msg and all(w in msg for w in words)


def test_a_plant_switch_is_zero_or_one():
    with pytest.raises(ParameterError, match="yaw_pitch_coupling"):
        parameters(overrides={"yaw_pitch_coupling": 0.5})


def test_list_names_the_presets_and_the_default(capsys):
    assert cli.main(["list"]) == 0
    out = capsys.readouterr().out
    assert all(name in out for name in presets.PRESETS)
    assert "tuned" in out.split("[default]")[0].splitlines()[-1]


def test_the_run_json_records_the_preset_and_every_value_it_set(tmp_path):
    assert cli.main(["run", "C1", "--duration", "0.2", "--out", str(tmp_path), "--quiet",
                     "--set", "controller.tau_psi=15"]) == 0
    meta = json.loads((tmp_path / "C1.json").read_text())
    assert meta["preset"] == "tuned" and meta["settings"]["controller"]["tau_psi"] == 15.0
    assert set(meta["settings"]["controller"]) == set(presets.CONTROLLER)
    assert set(meta["settings"]["sensors"]) == set(presets.SENSORS)


# --- plant switches, against computations made here ---------------------------------------------

def _taut(plant: Plant, **state):
    x = plant.state(z_b=plant.floating_z_b(plant.state()), **state)
    keep = [i for i, k in enumerate(plant.names) if k not in ("r", "r_d")]
    u = [1.5 * plant.params["m_u"] * plant.params["g"], 0, 0, 0]      # pulling: T > 0
    xd, T = plant.model["f_taut_paper"](x[keep], u, plant.p, 0.0, plant.model.env_vector())
    names = [k for k in plant.names if k not in ("r", "r_d")]
    return float(np.asarray(xd).ravel()[len(names) // 2 + names.index("psi_b")]), float(T)


@pytest.mark.parametrize("psi_b", [0.0, 0.3])
def test_yaw_pitch_coupling_feeds_the_tethers_pitch_moment_into_yaw_through_the_expanded_inertia(psi_b):
    """Buoy at rest in still water, tether at alpha = 0.8, varphi = 0: body moment of the tether
    r_GH x T e_r. Switch on: psi_dd = [J^-1]_3 . m with J the implicitly expanded inertia (inverted
    here with numpy); off: m_z / (J_zz + a66) (the Lagrange row)."""
    p = {"a44": 0.625, "a55": 0.625, "a66": 12.5}
    alpha = 0.8
    for on in (0.0, 1.0):
        plant = Plant({**p, "yaw_pitch_coupling": on}, coupling="paper")
        psi_dd, T = _taut(plant, alpha=alpha, psi_b=psi_b)
        assert T > 10.0
        P = plant.params
        c, s = np.cos(psi_b), np.sin(psi_b)
        e_body = np.array([[c, s, 0], [-s, c, 0], [0, 0, 1]]) @ np.array([np.cos(alpha), 0, np.sin(alpha)])
        m = np.cross([P["x_GH_b"], 0, 0], T * e_body)
        J = np.tile([P["J_b_xx"], P["J_b_yy"], P["J_b_zz"]], (3, 1)) + np.diag([P["a44"], P["a55"], P["a66"]])
        expect = (np.linalg.inv(J) @ m)[2] if on else m[2] / (P["J_b_zz"] + P["a66"])
        assert psi_dd == pytest.approx(expect, rel=1e-9, abs=1e-12)
        if on:
            assert -np.linalg.inv(J)[2, 1] / np.linalg.inv(J)[2, 2] == pytest.approx(0.232, abs=5e-4)
            assert psi_dd > 1e-3 if psi_b == 0 else True       # the pull's pitch moment alone turns it


def _hydro(switches: dict, nu: tuple) -> tuple[sp.Matrix, sp.Matrix]:
    from derivation import model
    from derivation import symbols as S
    D1, D2, _ = model.hydro(sp.Matrix(nu), sp.zeros(3, 1), sp.Rational(1, 16))
    vals = {S.P[k]: v for k, v in {**TABLE1, **switches}.items()}
    return D1.xreplace(vals).evalf(), D2.xreplace(vals).evalf()


def _ittc(u: float) -> float:
    Re = max(abs(u) * TABLE1["l_b"] / TABLE1["nu_w"], TABLE1["Re_min"])
    return 0.075 / (np.log10(Re) - 2) ** 2


def test_skin_friction_per_axis_takes_each_axis_reynolds_number():
    """(20) at nu = (3, 0.7, 0.2) m/s, h_im = 1/16 m: D_S,i = 1/2 rho C_S A_wt |nu_i| with C_S from the
    surge speed (off) or from nu_i (on)."""
    nu = (3.0, 0.7, 0.2)
    A = TABLE1["l_b"] * TABLE1["h_b"] + 2 * (TABLE1["l_b"] + TABLE1["h_b"]) / 16
    for on in (0.0, 1.0):
        D1, _ = _hydro({"skin_friction_per_axis": on}, nu)
        for i in range(3):
            C = _ittc(nu[i]) if on else _ittc(nu[0])
            assert float(D1[i, i]) == pytest.approx(TABLE1[f"b{i + 1}{i + 1}"] + 0.5 * 1000 * C * A * abs(nu[i]), rel=1e-12)


def test_wetted_end_faces_off_leaves_the_long_sides_and_the_bottom():
    """(20) at h_im = 1/16 m: A_wt = l_b h_b + 2 (l_b + h_b) h_im with the end faces (default), l_b h_b +
    2 l_b h_im without (the authors'); and the generated surge damping D'_b,11 of (66) scales by that ratio."""
    nu = (3.0, 0.7, 0.2)
    l_b, h_b = TABLE1["l_b"], TABLE1["h_b"]
    A = {1.0: l_b * h_b + 2 * (l_b + h_b) / 16, 0.0: l_b * h_b + 2 * l_b / 16}
    for e in (1.0, 0.0):
        D1, _ = _hydro({"wetted_end_faces": e}, nu)
        assert float(D1[0, 0]) == pytest.approx(0.5 * 1000 * _ittc(3.0) * A[e] * 3.0, rel=1e-12)
    D11 = {}
    for e in (1.0, 0.0):
        plant = Plant({"wetted_end_faces": e})
        te = plant.model.casadi("tension_estimate")
        D11[e] = float(te([7.0, 0.8, 0.0], 0.0, np.zeros(3), 3.0, 0.0, 0.0, 0.0, 1 / 16, plant.p)[1])
    assert D11[0.0] / D11[1.0] == pytest.approx(A[0.0] / A[1.0], rel=1e-12)


def test_authors_heave_damping_is_their_init_formula():
    """Their init: b_33 = 2 m_b mean(omega_h), omega_h = 2 pi / [8; 5] s, m_b = rho_w h_b^2 l_b / 4 =
    12.5 kg, i.e. 25.525 N s/m (Table 1: 27.5); the authors preset's plant takes it, and with the buoy at
    rest in heave it is the whole generated heave damping D'_b,33 (skin friction vanishes at w = 0)."""
    b33 = 2 * (1000 * 0.25 ** 2 * 0.8 / 4) * (2 * np.pi / 8 + 2 * np.pi / 5) / 2
    assert b33 == pytest.approx(25.5254, abs=1e-4)
    sc = config.load("C1", ["preset=authors"])
    assert sc.settings["plant"]["b33"] == pytest.approx(b33, rel=1e-12)
    plant, *_ = R.setup(sc)
    assert plant.params["b33"] == pytest.approx(b33, rel=1e-12)
    assert config.load("C1").settings["plant"].get("b33") is None and TABLE1["b33"] == 27.5
    for value in (TABLE1["b33"], b33):
        D1, _ = _hydro({"b33": value}, (3.0, 0.7, 0.0))
        assert float(D1[2, 2]) == pytest.approx(value, rel=1e-12)


def test_rotational_skin_friction_off_leaves_the_radiation_damping():
    nu = (3.0, 0.7, 0.2)
    _, on = _hydro({"b66": 1.0}, nu)
    _, off = _hydro({"b66": 1.0, "skin_friction_rotational": 0.0}, nu)
    assert [float(off[i, i]) for i in range(3)] == [0.0, 0.0, 1.0]
    D1, _ = _hydro({"b66": 1.0}, nu)
    assert float(on[2, 2]) == pytest.approx(1.0 + float(D1[1, 1]) * TABLE1["l_b"] ** 2 / 12, rel=1e-12)


# --- sensor model -------------------------------------------------------------------------------

def test_authors_run_sensors_have_their_logged_errors_shared_by_group_and_no_heading_error():
    spec = SensorSpec(model="authors_run", sample_rate_hz=500.0)
    e = draw(spec, 50000, seed=3, dt=0.002)
    col = {n: e[:, SIGNALS.index(n)] for n in SIGNALS}
    assert np.all(col["psi_b"] == 0)
    for names, _, _, _, mav in AUTHORS_RUN:
        assert np.mean(np.abs(col[names[0]])) == pytest.approx(mav, rel=1e-12)
        assert all(np.array_equal(col[n], col[names[0]]) for n in names)
    gps = col["x_u"]
    assert np.corrcoef(gps[:-1], gps[1:])[0, 1] > 0.99         # 20 Hz samples through two 15 rad/s lags
    assert not np.any(draw(dataclasses.replace(spec, enabled=False), 10, 0, 0.002))


# --- controller options, on the DSVCS step run from Python --------------------------------------

def _ctl(preset: str = "tuned", **options) -> DSVCS:
    sc = config.load("C1", [f"preset={preset}"])
    plant, ctl, *_ = R.setup(sc, noise=False)
    return dataclasses.replace(ctl, rows=[], **options)


def _coupled_state(plant: Plant, psi_b: float = 0.2, u: float = 4.0, beta: float = 0.0):
    """Taut at alpha = 45 deg, the buoy moving at u in the direction psi_b + beta."""
    x = plant.state(alpha=np.pi / 4, psi_b=psi_b, x_b_d=u * np.cos(psi_b + beta), y_b_d=u * np.sin(psi_b + beta))
    x[plant.names.index("z_b")] = plant.floating_z_b(x)
    return x


def test_the_authors_tension_estimate_is_their_surge_damping_times_the_speed_error():
    """T_hat = D'_b,11(u_b_bar) |u_b_bar - u_b| / cos(alpha_bar), at least 5 N, while coupled (the
    skin-friction coefficient recomputed here, at the floating draft)."""
    ctl = _ctl("tuned", tension_estimate="authors", dt=0.02)
    x = _coupled_state(ctl.plant, psi_b=0.0, u=1.0)
    k = int(round(30.0 / ctl.dt))                      # coupled, velocity mode, u_b_bar = 5
    ctl.k = k
    ctl._c[ctl.state.slices["coupled"]] = 1.0
    ctl._c[ctl.state.slices["ramp"]] = 1.0
    ctl(k * ctl.dt, x, True)
    P = ctl.plant.params
    ub = ctl.refs["u_b_ref"][k]
    h_im = P["m_b"] / (P["rho_w"] * P["l_b"] * P["h_b"])
    A = P["l_b"] * P["h_b"] + 2 * (P["l_b"] + P["h_b"]) * h_im
    D11 = P["b11"] + 0.5 * P["rho_w"] * _ittc(ub) * A * ub
    alpha_ref = np.radians(ctl.columns(np.array(ctl.rows).T)["alpha_ref_deg"][0])
    expect = max(D11 * abs(ub - 1.0) / np.cos(alpha_ref), ctl.T_min)
    assert ctl.logged("T_hat")[0] == pytest.approx(expect, rel=1e-9)


def test_clamps_bound_the_spherical_force_of_the_outer_law():
    plant = Plant()
    outer = L.laws(plant.model, L.AUTHORS, L.Clamps())["outer"]
    free = L.laws(plant.model, L.AUTHORS)["outer"]
    mg, c = plant.params["m_u"] * plant.params["g"], L.Clamps()
    X1, X2 = np.array([6.0, 0.8, 0.0]), np.zeros(3)
    for e in (-10.0, 10.0):                                  # far outside the error clamps
        R_ = np.column_stack([X1 + [e, e, e], np.zeros(3), np.zeros(3)])
        args = (X1, X2, 0.0, 0.0, 0.0, np.zeros(3), np.zeros(3), R_, [0, 0], np.zeros(3), np.zeros(3), 0.0, 0.0, 0.0,
                plant.p, 1.0, 0.0, 0.0, 0.0)
        U, U_free = (np.asarray(f(*args)[3]).ravel() for f in (outer, free))
        assert U[0] >= c.u_r_min_dc * mg - 1e-9
        assert c.u_alpha[0] * mg - 1e-9 <= U[1] <= c.u_alpha[1] * mg + 1e-9 and abs(U[2]) <= c.u_varphi * mg + 1e-9
        assert np.max(np.abs(U_free)) > np.max(np.abs(U)) + 1.0


def test_the_gain_schedule_scales_only_the_surge_row():
    """k_v multiplies k'_P and k'_I of u_b: the velocity law's nu_0 moves by (k_v - 1) (-k'_P e), the
    other rows not (read through b U = M nu - Phi T - H of (58))."""
    plant = Plant()
    outer = L.laws(plant.model, L.AUTHORS)["outer"]
    terms = plant.model.casadi("terms_cp")
    X1, X2 = np.array([7.0, 0.8, 0.1]), np.zeros(3)
    R_ = np.column_stack([X1, np.zeros(3), np.zeros(3)])
    U = {k: np.asarray(outer(X1, X2, 4.0, 0.1, 0.0, np.zeros(3), np.zeros(3), R_, [5.0, 0.0], np.zeros(3),
                             np.zeros(3), 20.0, 1.0, 0.0, plant.p, k, 1.0, 0.0, 0.0)[3]).ravel() for k in (1.0, 2.5)}
    M, Phi, H, b = (np.asarray(o) for o in terms(X1, X2, 0.1, 0.0, np.zeros(3), plant.p)[:4])
    nu = {k: np.linalg.solve(M, b @ U[k] + Phi.ravel() * 20.0 + H.ravel()) for k in U}
    assert nu[2.5][0] - nu[1.0][0] == pytest.approx(1.5 * -L.AUTHORS.kP_v[0] * (4.0 - 5.0), rel=1e-9)
    assert np.allclose(nu[2.5][1:], nu[1.0][1:], atol=1e-9)


def test_integrator_bounds_hold_the_integrators():
    ctl = _ctl("tuned", integrator_bounds=presets.INTEGRATOR_BOUNDS["authors"])
    x = ctl.plant.state(alpha=0.2, r=3.0)                    # far from every reference
    for k in range(2000):
        ctl(k * ctl.dt, x, False)
    c = ctl.state.split(ctl._c)
    b = np.array(presets.INTEGRATOR_BOUNDS["authors"])
    assert np.all(np.abs(c["I_dc"]) <= b[:3] + 1e-12) and np.all(np.abs(c["I_att"]) <= b[3:] + 1e-12)
    assert np.allclose(np.abs(c["I_dc"][:2]), b[:2])           # the r and alpha integrators sit on their bounds


def test_without_the_heading_filter_the_controller_takes_the_measured_heading():
    """Noisy heading (5 deg), the buoy moving at 5 m/s 0.5 rad off its heading: off, the surge error the
    controller integrates jitters with the measured psi_b (u sin(0.5) times its noise); on, the
    filter averages it out."""
    out = {}
    for on in (True, False):
        sc = config.load("C1")
        plant, ctl, *_ = R.setup(sc, noise=True)
        ctl = dataclasses.replace(ctl, rows=[], heading_filter=on, windup_band=np.inf,
                                  sensors=SensorSpec(mav=tuple(np.radians(5.0) if n == "psi_b" else 0.0 for n in SIGNALS)))
        x = _coupled_state(plant, psi_b=0.3, u=5.0, beta=0.5)
        k0 = int(round(40.0 / ctl.dt))
        ctl.k = k0
        inc = []
        for k in range(k0, k0 + 400):
            before = ctl.state.split(ctl._c)["I_cp"][0]
            ctl(k * ctl.dt, x, True)
            inc.append(ctl.state.split(ctl._c)["I_cp"][0] - before)
        out[on] = np.std(inc[200:]) / ctl.dt
    sigma = np.radians(5.0) * np.sqrt(np.pi / 2)
    assert out[False] == pytest.approx(5.0 * np.sin(0.5) * sigma, rel=0.15) and out[True] < 0.2 * out[False]


def test_the_authors_heave_filter_gives_a_smoothed_alpha_reference():
    """(46) with z_b through 1/(0.05 s + 1)^2: after a 1 mm heave step of the buoy, alpha_bar moves by
    the cascade's response (two backward-Euler lags, computed here) times its move without the filter."""
    res, n = {}, 4
    for hf in ("tuned", "authors"):
        ctl = _ctl("tuned", heave_filter=hf)
        x = _coupled_state(ctl.plant, u=0.0)
        for k in range(50):
            ctl(k * ctl.dt, x, False)
        x[ctl.plant.names.index("z_b")] += 0.001
        for k in range(50, 50 + n):
            ctl(k * ctl.dt, x, False)
        res[hf] = ctl.logged("alpha_ref")[-1] - ctl.logged("alpha_ref")[49]
    g, y = ctl.dt / (0.05 + ctl.dt), np.zeros(2)
    for _ in range(n):
        y = np.array([y[0] + g * (1 - y[0]), y[1] + g * (y[0] - y[1])])
    assert res["authors"] == pytest.approx(y[1] * res["tuned"], rel=0.02) and abs(res["tuned"]) > 1e-5


def test_rate_hz_sets_the_control_period():
    ctl = _ctl("tuned", dt=0.002)
    assert ctl.dt == 0.002 and len(ctl.errors) == int(np.ceil(ctl.t_end / 0.002)) + 2
    assert presets.controller_options(presets.resolve("tuned", controller={"rate_hz": 500}))["dt"] == 0.002


def test_paper_gains_are_section_4_1_as_printed_and_the_corrected_set_swaps_alpha_varphi_kI_kD():
    g, c = L.PAPER, L.PAPER_CORRECTED
    assert (g.kP, g.kI, g.kD) == ((45, 9.6, 9.6), (9, 5.6, 5.6), (19.5, 1.6, 1.6))
    assert (g.kP_att, g.kI_att, g.kD_att) == ((10, 10, 30), (0.2, 0.2, 0.6), (5, 5, 15))
    assert c.kI[1:] == g.kD[1:] and c.kD[1:] == g.kI[1:] and c.kI_v[1:] == g.kD_v[1:]


def test_the_authors_preset_runs_c2_as_they_ran_it_and_c2_stays_the_papers_text_without_it():
    """authors-code.md, "Scenarios as the authors ran them": one wave of 0.6 m, 5.0 s, sigma 0, and b33 from
    their init's formula 2 m_b mean(2 pi / T) over the periods (5, 4) s; recorded in settings.scenario; a
    --set still overrides the preset's value, and other presets and scenarios are untouched."""
    a = config.load("C2", ["preset='authors'"])
    assert (a.env.waves.A, a.env.waves.T, a.env.waves.sigma) == ((0.6,), (5.0,), (0.0,))
    assert a.settings["plant"]["b33"] == pytest.approx(2 * 12.5 * np.mean([2 * np.pi / 5, 2 * np.pi / 4]), rel=1e-12)
    assert a.settings["scenario"]["environment"]["waves"][0]["A"] == 0.6
    paper = config.load("C2")
    assert (paper.env.waves.A, paper.env.waves.T, paper.env.waves.sigma) == ((0.75,), (5.7,), (np.pi,))
    assert "scenario" not in paper.settings
    mine = config.load("C2", ["preset='authors'", "plant.b33=20"])
    assert mine.settings["plant"]["b33"] == 20.0 and mine.env.waves.A == (0.6,)
    assert "scenario" not in config.load("C1", ["preset='authors'"]).settings
