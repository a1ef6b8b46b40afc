"""The lumped-mass tether as the scenarios' plant (issue 26): the [tether] table and its bad input, the
multirate plant step against the coupled RK4 step, the closed loop with the line, and its results."""
from __future__ import annotations

import numpy as np
import pytest

import tethered_uav as tu
from benchmarks.tether_rigid import CENTRES, STIFFER, lumped_sets, measures
from tethered_uav import cli
from tethered_uav.errors import TetheredUAVError
from tethered_uav.io.results import RunResult
from tethered_uav.model.compiled import FastFunction, compile_function
from tethered_uav.model.tether_lumped import LINE_TYPES
from tethered_uav.scenarios import config, tether
from tethered_uav.scenarios import run as scenarios_run
from tethered_uav.sim import lumped
from tethered_uav.sim import tether_lumped as TL


def lumped_plant(**params) -> lumped.LumpedPlant:
    return lumped.LumpedPlant(tether.resolve({"model": "lumped"}, "test"), params)


def test_the_tether_table_defaults_to_the_rigid_tether_and_fills_in_the_line():
    assert config.load("C2").tether == {"model": "rigid"}
    sc = config.load("C2", ["tether.model=lumped", "tether.line=power_tether", "tether.EA=2e5", "tether.N=20"])
    kind = LINE_TYPES["power_tether"]
    assert sc.tether == {"model": "lumped", "line": "power_tether", "N": 20, "w": kind.w, "d": kind.d, "EA": 2e5,
                         "BA": kind.BA, "C_dn": kind.C_dn, "C_dt": kind.C_dt, "integrator": "semi_implicit"}
    assert config.load("C2", ["tether.model=lumped"]).tether["N"] == 10        # the manifest's default


BAD = [
    ("tether.model=elastic", "tether.model 'elastic' is unknown (known: rigid, lumped)"),
    ("tether.EA=0", "tether.EA: expected a finite number of N in (0, 1e+09], got 0"),
    ("tether.EA=-2e5", "tether.EA: expected"), ("tether.w=0", "tether.w: expected"), ("tether.w=-0.1", "tether.w"),
    ("tether.d=0", "tether.d: expected"), ("tether.N=0", "tether.N: expected an integer in [2, 40]"),
    ("tether.N=-3", "tether.N"), ("tether.N=1.5", "tether.N"), ("tether.BA=-1", "tether.BA"),
    ("tether.C_dn=-1", "tether.C_dn"), ("tether.N=5", "tether.N = 5: the lumped line's coupled step is generated for "
                                                      "N = 10 and 20 only"),
    ("tether.line=rope", "tether.line 'rope' is unknown (known: dyneema_3mm, power_tether)"),
    ("tether.EA=1e9", "too stiff for the bodies' step: 68 RK4 steps per 0.002 s plant step"),
    ("tether.w=1e-5", "steps of the line per 0.002 s plant step"),   # its highest mode: too many steps
    ("tether.BA=6000", "or take tether.integrator = 'implicit'"),     # overdamped: semi-implicit Euler would take 8000
    ("tether.integrator=rk9", "tether.integrator 'rk9' is unknown (known: semi_implicit, implicit)"),
    ("parameters.l=0.35 schedule.r_hover=0.3", "parameter l = 0.35 violates l > |r_GH,b| + |r_GH,u| = 0.4"),
    ("parameters.l=3 schedule.r_hover=2.9", "tether: the hinges start 3.2"),   # shorter than the start's hinges
]


@pytest.mark.parametrize("assignment, fragment", BAD, ids=[b for b, _ in BAD])
def test_bad_tether_input_is_one_line_and_exit_2(assignment, fragment, tmp_path, capsys):
    out = tmp_path / "out"
    sets = [] if assignment.startswith("tether.model") else ["--set", "tether.model=lumped"]
    sets += [a for one in assignment.split() for a in ("--set", one)]
    code = cli.main(["run", "C1", "--duration", "1", "--out", str(out), *sets])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and err[0].startswith("tethered-uav: ") and fragment in err[0], err
    assert not out.exists()


@pytest.mark.parametrize("sets, fragment", [
    (["tether.EA=2e5"], "tether.EA applies to the lumped tether only (tether.model = 'rigid'), so it would be ignored"),
    (["tether.integrator=implicit"], "tether.integrator applies to the lumped tether only"),
    (["tether.model=lumped", "control=nmpc"], "runs in the compiled closed loop of the DSVCS only"),
])
def test_tether_settings_that_would_be_ignored_are_refused(sets, fragment):
    with pytest.raises(TetheredUAVError, match=fragment.replace("(", r"\(").replace(")", r"\)")):
        config.load("C1", sets)


def test_the_lumped_tether_is_refused_by_the_stepped_plant_before_it_is_built(monkeypatch):
    def built(*args, **kwargs):
        raise AssertionError("the lumped plant was built before the refusal")
    monkeypatch.setattr(scenarios_run, "LumpedPlant", built)
    with pytest.raises(TetheredUAVError, match="runs in the compiled closed loop only"):
        tu.run("C1", duration=1.0, engine="stepped", set=["tether.model=lumped"])


def test_a_line_too_short_for_the_start_is_refused_before_the_closed_loop_is_compiled(monkeypatch):
    from tethered_uav.sim import closed_loop

    def compiled(*args, **kwargs):
        raise AssertionError("the closed loop was compiled before the refusal")
    monkeypatch.setattr(closed_loop, "compile_rollout", compiled)
    with pytest.raises(TetheredUAVError, match="the hinges start 3.2"):
        tu.run("C1", duration=1.0, set=["tether.model=lumped", "parameters.l=3", "schedule.r_hover=2.9"])


def test_the_euler_step_limit_is_the_highest_modes_stability_bound():
    """Semi-implicit Euler on x_dd + 2 zeta omega x_d + omega^2 x = 0: the spectral radius of its update is 1 at
    the limit (just below: at most 1, just above: more), for both line types and N = 10 and 20."""
    for kind in LINE_TYPES:
        for n in (10, 20):
            line = TL.Line(kind, 7.0, n)
            w, z = line.omega_max, line.zeta_max

            def radius(h: float) -> float:
                c = 2 * z * w * h
                M = np.array([[1 - (w * h) ** 2, h * (1 - c)], [-h * w * w, 1 - c]])   # (x, v) -> (x, v) next
                return max(abs(np.linalg.eigvals(M)))
            h = line.euler_step_limit
            assert radius(0.999 * h) <= 1 + 1e-9 and radius(1.001 * h) > 1 + 1e-6, (kind, n)


@pytest.fixture(scope="module", params=[(2.5e5, 0.02), (1e6, 0.06)], ids=["EA=2.5e5", "EA=1e6"])
def pulled(request):
    """A lumped plant (Dyneema line, N = 10, its EA or four times it, the buoy's hinge 0.4 m ahead) from a state
    with the line slack, its hinges 6.55 m apart, and 60 N of thrust tilted towards the tether's direction:
    the line snaps taut within 0.2 s."""
    EA, mean_tol = request.param
    plant = lumped.LumpedPlant(tether.resolve({"model": "lumped", "EA": EA}, "test"), {})
    x0 = plant.state(alpha=0.9, r=7.0, theta_u=0.3)
    x0[plant.names.index("z_b")] = plant.floating_z_b(x0)
    H_b, _, H_u, _ = plant.hinges(x0)
    y0 = TL.line_state(plant.line.straight(H_b, H_u))
    return plant, x0, y0, np.array([60.0, 0.0, 0.0, 0.0]), mean_tol


def _through_the_snap(pulled, multirate: lumped.LumpedPlant, n_steps: int = 250, opt: str = "-O0"
                      ) -> tuple[np.ndarray, ...]:
    """The pulled plant's 0.5 s through the snap by ``step_lumped`` (bodies and line in one RK4 system) and by the
    multirate plant step of ``multirate``, compiled at ``opt``: the tensions at the UAV and the states, (T_exact,
    T_multi, x_exact, x_multi); asserts that the line snapped."""
    plant, x0, y0, u, _ = pulled
    dt, env = plant.dt, plant.env_at(0.0)
    exact = TL.step_lumped(plant.line, dt, TL.substeps(plant.line, dt))
    multi = FastFunction(compile_function(lumped.plant_step(multirate), opt=opt))
    out = lumped.line_outputs(plant)
    za, ya, zb, yb = np.r_[x0, u], y0, np.r_[x0, u], y0
    Ta, Tb, xa, xb = [], [], [], []
    for k in range(n_steps):
        za, ya = (np.asarray(o).ravel() for o in exact(za, ya, u, plant.line.vector, plant.p, k * dt, env, plant.act))
        zb, yb = (o.copy() for o in multi(zb, yb, u, k * dt, plant.p, env, plant.act, plant.line.vector))
        for z, y, T, xs in ((za, ya, Ta, xa), (zb, yb, Tb, xb)):
            T.append(float(out(z[:20], y, plant.line.vector, plant.p, (k + 1) * dt, env)[0]))
            xs.append(z[:20])
    Ta, Tb, xa, xb = map(np.array, (Ta, Tb, xa, xb))
    assert Ta.max() > 3 * Ta[:50].max() + 50          # it snapped
    return Ta, Tb, xa, xb


def test_the_multirate_step_follows_the_coupled_rk4_step(pulled):
    """The plant's multirate step (the line in n_sub Euler steps along the hinges' extrapolated paths, the
    bodies in k_body RK4 steps per 2 ms: 2 and 3) against ``step_lumped`` (bodies and line in one RK4 system,
    20 and 40 steps per 2 ms) over 0.5 s through the snap: the buoy within 0.5 mm, alpha within 0.1 mrad, r
    within 2 mm (the UAV bounces on the line's stretch, EA / l = 36 kN/m: 1 mm is 36 N), the snap's peak
    tension at the UAV within 2 % and the mean tension within 2 % and 6 % (measured 1.0 % and 5.1 %: the
    phase of the UAV's bounce on the stiffer line). (One body step per
    plant step and the hinges extrapolated at constant velocity, as MoorDyn's coupling moves a line's ends,
    put the peak 10 % low and the buoy 1 mm off at EA = 2.5e5 N; one body step with the parabolic paths,
    5 % low at EA = 1e6 N.)"""
    plant, mean_tol = pulled[0], pulled[-1]
    Ta, Tb, xa, xb = _through_the_snap(pulled, plant)
    for name, tol in (("x_b", 5e-4), ("z_b", 5e-4), ("alpha", 1e-4), ("r", 2e-3)):
        i = plant.names.index(name)
        assert np.abs(xa[:, i] - xb[:, i]).max() < tol, name
    assert abs(Ta.max() - Tb.max()) < 0.02 * Ta.max()
    assert abs(Ta.mean() - Tb.mean()) < mean_tol * Ta.mean()


def test_the_implicit_multirate_step_follows_the_coupled_rk4_step(pulled):
    """With tether.integrator = "implicit" the line's steps are backward Euler (``line_substep_implicit``), four per
    body step (8 and 12 per 2 ms against 36 and 60 semi-implicit ones): against ``step_lumped`` over the same 0.5 s
    through the snap the buoy within 3 mm, alpha within 0.2 mrad, r within 1.5 cm, the snap's peak tension at the UAV
    within 10 % (below: backward Euler damps the line's fast modes) and the mean tension within 5 % (measured
    1.5 and 1.9 mm, 0.04 and 0.07 mrad, 7.6 and 9.7 mm, 3.5 % and 8.0 %, 3.5 % and 0.3 %; with two steps per body
    step, twice those errors: first order)."""
    plant = pulled[0]
    implicit = lumped.LumpedPlant({**plant.spec, "integrator": "implicit"}, {})
    assert implicit.n_sub == lumped.IMPLICIT_STEPS * plant.k_body < plant.n_sub / 4
    Ta, Tb, xa, xb = _through_the_snap(pulled, implicit)
    for name, tol in (("x_b", 3e-3), ("z_b", 3e-3), ("alpha", 2e-4), ("r", 1.5e-2)):
        i = plant.names.index(name)
        assert np.abs(xa[:, i] - xb[:, i]).max() < tol, name
    assert 0 < Ta.max() - Tb.max() < 0.1 * Ta.max()
    assert abs(Ta.mean() - Tb.mean()) < 0.05 * Ta.mean()


@pytest.mark.slow
def test_a_heavily_damped_line_tows_with_the_implicit_step(c2_lumped):
    """The Dyneema line with BA = 6000 N s (the UAV's bounce on the line about critically damped; its highest mode's
    damping ratio 220, which semi-implicit Euler would step 8000 times per 2 ms: refused, see BAD) runs C2 with
    tether.integrator = "implicit": the DSVCS couples, the line stays taut once the pull is on and tows the buoy, and
    the snap no longer rebounds: slack for at most 0.5 s after the first taut instant and a fifth of the lightly
    damped line's (measured 0.2 s against 3.1 s, 3 switches against 37), at the price of the damper's higher peak
    (626 N against 255 N)."""
    def slack_after_first_taut(r):
        t, taut = r["t"], r["coupled"] > 0
        return float(np.sum(~taut & (t > t[np.argmax(taut)])) * (t[1] - t[0]))
    damped = tu.run("C2", duration=25.0, set=["tether.model=lumped", "tether.BA=6000", "tether.integrator=implicit"])
    light = c2_lumped
    assert damped.completed and damped.meta["tether"]["integrator"] == "implicit"
    t, taut = damped["t"], damped["coupled"] > 0
    assert 10.0 < t[np.argmax(taut)] < 16.0
    late = t > 20.0
    assert taut[late].all() and damped["u_b"][late].mean() > 2.0
    assert slack_after_first_taut(damped) < min(0.5, 0.2 * slack_after_first_taut(light))


@pytest.fixture(scope="module")
def c2_lumped():
    """C2 with the lumped Dyneema line for 25 s (the pull starts at 10 s), through the compiled closed loop."""
    return tu.run("C2", duration=25.0, set=["tether.model=lumped"])


def test_the_dsvcs_couples_and_tows_with_the_lumped_line(c2_lumped):
    """The controller reads r, alpha, varphi of the bodies as they are: it couples, the line snaps taut (it pulls
    with more than its weight, straight within 1 %; it bounces slack and taut a few times within 6 s, the
    stiff line's snaps) and pulls the buoy up to speed; the tension at both ends is positive while taut, the
    stretch T / EA to 10 %."""
    r = c2_lumped
    assert r.completed and r.meta["warnings"] == []
    t, taut = r["t"], r["coupled"] > 0
    first = t[np.argmax(taut)]
    assert 10.0 < first < 16.0
    late = t > 20.0
    assert taut[late].all() and r["u_b"][late].mean() > 2.0
    on = taut & late
    assert np.all(r["T"][on] > 0) and np.all(r["T_b"][on] > 0)
    EA, L = r.meta["tether"]["EA"], r.meta["parameters"]["l"]
    assert abs(np.median(r["stretch"][on]) - np.median(r["T"][on]) / EA) < 0.1 * np.median(r["T"][on]) / EA
    assert np.all(r["r"][on] > L)        # the buoy's hinge 0.4 m ahead: r, centre to centre, is longer than L


def test_the_lumped_run_records_its_line_and_draws_it(c2_lumped, tmp_path):
    """The JSON records every value of the line; NAME_tether.npz holds its polyline per row, from the buoy's
    hinge to the UAV's (the UAV's centre when its hinge offset is 0); load reads it back and checks it;
    figures draw NAME_tether.*."""
    r = c2_lumped
    spec = r.meta["tether"]
    assert spec == {"model": "lumped", "line": "dyneema_3mm", "N": 10, **{k: getattr(LINE_TYPES["dyneema_3mm"], k)
                                                                         for k in tether.VALUES},
                    "integrator": "semi_implicit"}
    line = r.arrays["line"]
    assert line.shape == (len(r["t"]), 3, 11)
    np.testing.assert_allclose(line[:, :, -1], np.column_stack([r["x_u"], r["y_u"], r["z_u"]]), atol=1e-9)
    seg = np.linalg.norm(np.diff(line, axis=2), axis=1).sum(axis=1)
    np.testing.assert_allclose(seg / r.meta["parameters"]["l"] - 1, r["stretch"], atol=1e-9)
    r.save(tmp_path)
    back = RunResult.load(tmp_path, "C2")
    np.testing.assert_array_equal(back.arrays["line"], line)
    assert cli.main(["figures", str(tmp_path), "C2", "--quiet"]) == 0
    assert (tmp_path / "C2_tether.png").is_file()
    (tmp_path / "C2_tether.npz").write_bytes(b"not the line")
    with pytest.raises(TetheredUAVError, match="C2_tether.npz: missing, or not the one C2.json records"):
        RunResult.load(tmp_path, "C2")


@pytest.mark.slow
def test_a_light_thin_line_at_the_centres_converges_to_the_rigid_tether():
    """C1 with the line's ends where the rigid model's kinematics put the tether, at the centres of gravity (its force
    at the hinges: ``tether_at_centres``): as the line's mass and diameter shrink (w / 10, d / 3: its weight,
    buoyancy and drag), the whole run comes to the rigid one. The buoy's position RMS difference falls from about
    1.1 m (the Dyneema line, which the UAV drags through the water) below the issue's 0.5 m (measured 0.39 m), and the
    first taut instant is within 0.15 s of the rigid tether's (the line counts as taut from 99 % of its length)."""
    ref = tu.run("C1")
    runs = [tu.run("C1", set=CENTRES + lumped_sets(*s)) for s in STIFFER[:2]]
    err = [measures(r, ref) for r in runs]
    assert 0.8 < err[0]["buoy_rms"] < 1.5 and err[1]["buoy_rms"] < min(0.5, 0.5 * err[0]["buoy_rms"])
    assert all(r.completed and r.meta["parameters"]["tether_at_centres"] == 1.0 for r in runs)
    assert abs(err[1]["d_first"]) < 0.15
