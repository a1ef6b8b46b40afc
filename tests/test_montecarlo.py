"""Monte Carlo runs of the compiled closed loop: seeds, spreads, batching, workers, Dask, the CLI."""
from __future__ import annotations

import json

import numpy as np
import pytest

from tethered_uav import cli
from tethered_uav.io import compare
from tethered_uav.scenarios import config
from tethered_uav.scenarios import montecarlo as mc
from tethered_uav.scenarios.run import simulate_compiled

D = 15.0            # s simulated per run: past the first taut tether (about 13 s)


def _same(a: mc.MonteCarlo, b: mc.MonteCarlo) -> bool:
    """Bit for bit the same seeds, parameters, status, metrics and series."""
    return (a.seeds == b.seeds and a.params == b.params and a.status == b.status
            and all(np.array_equal([m[k] for m in a.metrics], [m[k] for m in b.metrics], equal_nan=True)
                    for k in a.metrics[0])
            and all(np.array_equal(a.series[s], b.series[s], equal_nan=True) for s in mc.SERIES))


@pytest.fixture(scope="module")
def base() -> mc.MonteCarlo:
    return mc.run("C1", 6, seed=3, duration=D, batch=4)


def test_seeds_come_from_the_seed_sequence_and_are_recorded(base):
    assert base.seeds == [int(s) for s in np.random.SeedSequence(3).generate_state(6, np.uint64)]
    assert mc.run_seeds(3, 2) == base.seeds[:2] and len(set(base.seeds)) == 6
    assert [r["seed"] for r in base.to_json()["per_run"]] == base.seeds


def test_same_seeds_same_results_with_one_and_two_workers(base):
    assert _same(base, mc.run("C1", 6, seed=3, duration=D, batch=2, workers=2))
    assert _same(base, mc.run("C1", 6, seed=3, duration=D, batch=6))
    assert not np.array_equal(mc.run("C1", 1, seed=4, duration=D).series["u_b"][0], base.series["u_b"][0])


def test_a_run_equals_simulate_compiled_for_its_seed(base):
    """Bit for bit one run at a time (``lanes=False``); in vector lanes to rounding (libmvec's sin, cos, exp, log
    and tanh are within 4 ulp; C1's series differ by at most 3e-12 relative over 100 s)."""
    single = mc.run("C1", 6, seed=3, duration=D, batch=4, lanes=False)
    assert base.widths == [base.to_json()["lane_widths"][0]] * 6 and base.widths[0] in (2, 4, 8)
    assert single.widths == [1] * 6 and (single.to_json()["lanes"], base.to_json()["lanes"]) == (False, True)
    for i in (0, 5):
        ref = simulate_compiled("C1", seed=base.seeds[i], duration=D)
        assert base.status[i] == single.status[i] == ref.status == "completed"
        m = list(compare.metrics(ref.table).values())
        assert np.array_equal(m, list(single.metrics[i].values()), equal_nan=True)
        np.testing.assert_allclose(list(base.metrics[i].values()), m, rtol=1e-10, atol=1e-12)
        for s in mc.SERIES:
            assert np.array_equal(single.series[s][i], ref.table[s]), s
            np.testing.assert_allclose(base.series[s][i], ref.table[s], rtol=1e-10, atol=1e-10, err_msg=s)
        assert not all(np.array_equal(base.series[s][i], ref.table[s]) for s in mc.SERIES)     # other C indeed


@pytest.mark.slow
def test_waves_in_lanes_equal_one_after_the_other_to_rounding():
    """C2 (a wave, the buoy's tilt, tether snaps): libmvec in lanes against libm, two runs of 20 s."""
    lanes, single = (mc.run("C2", 2, seed=1, duration=20.0, lanes=on) for on in (True, False))
    assert lanes.widths[0] > 1 and single.widths == [1, 1] and lanes.status == single.status == ["completed"] * 2
    for s in mc.SERIES:
        np.testing.assert_allclose(lanes.series[s], single.series[s], rtol=1e-10, atol=1e-10, err_msg=s)


def test_without_a_cxx_compiler_the_runs_go_one_after_the_other_with_a_warning(base, monkeypatch, tmp_path):
    monkeypatch.setenv("CXX", str(tmp_path / "no-such-c++"))
    monkeypatch.setenv("TETHERED_UAV_CACHE", str(tmp_path / "cache"))
    mc._lane_function.cache_clear()
    try:
        with pytest.warns(mc.LanesWarning, match="one after the other, not in vector lanes .*C\\+\\+ compiler"):
            run = mc.run("C1", 2, seed=3, duration=D)
    finally:
        mc._lane_function.cache_clear()
    assert run.widths == [1, 1] and run.to_json()["lanes"] is True and run.to_json()["lane_widths"] == [1]
    assert _same(run, mc.run("C1", 2, seed=3, duration=D, lanes=False))


def test_the_band_contains_the_median(base):
    for s in mc.SERIES:
        lo, med, hi = base.band(s)
        assert np.all(lo <= med) and np.all(med <= hi), s
    for k, a in base.aggregate.items():
        if a["n"]:
            v = [m[k] for m in base.metrics if np.isfinite(m[k])]
            assert a["p5"] <= np.median(v) <= a["p95"] and a["mean"] == pytest.approx(np.mean(v)), k
    assert base.stopped == 0 and base.aggregate["first taut (s)"]["n"] == 6


def test_spreads_draw_the_parameters_and_the_runs_use_them():
    spreads = {"m_b": ("normal", 0.05), "l": ("uniform", 6.9, 7.1)}
    run = mc.run("C1", 3, seed=5, spreads=spreads, duration=D, lanes=False)
    for s, p in zip(run.seeds, run.params):
        rng = np.random.default_rng(np.random.SeedSequence(s).spawn(1)[0])
        assert p == {"l": rng.uniform(6.9, 7.1), "m_b": 12.5 * (1 + 0.05 * rng.standard_normal())}
    assert len({p["m_b"] for p in run.params}) == 3
    # the run is the scenario with those parameters (l also moves the schedule's pull distance)
    p = run.params[1]
    sc = config.load("C1", [f"parameters.{k}={v!r}" for k, v in p.items()])
    assert sc.schedule.r_pull == p["l"]
    ref = simulate_compiled(sc, seed=run.seeds[1], duration=D)
    assert np.array_equal(list(compare.metrics(ref.table).values()), list(run.metrics[1].values()), equal_nan=True)
    assert run.to_json()["per_run"][1]["parameters"] == p


@pytest.mark.parametrize("spreads,message", [
    ({"m_bb": ("normal", 0.1)}, "no such parameter .*did you mean 'm_b'"),
    ({"m_b": ("gauss", 0.1)}, "unknown kind 'gauss'"),
    ({"m_b": ("uniform", 1.0)}, "uniform takes 2 finite numbers"),
    ({"m_b": ("normal", -0.1)}, "std must be >= 0"),
    ({"m_b": ("uniform", 13.0, 12.0)}, "lo <= hi"),
])
def test_a_bad_spread_is_a_clear_error(spreads, message):
    with pytest.raises(ValueError, match=message):
        mc.run("C1", 1, spreads=spreads, duration=1.0)


def test_the_cli_writes_json_and_figure(tmp_path, capsys):
    out = tmp_path / "mc"
    assert cli.main(["montecarlo", "C1", "--runs", "3", "--seed", "7", "--duration", "2", "--spread",
                     "m_b=normal:0.02", "--out", str(out)]) == 0
    data = json.loads((out / "montecarlo.json").read_text())
    assert (data["scenario"], data["runs"], data["seed"], data["stopped"]) == ("C1", 3, 7, 0)
    assert [r["seed"] for r in data["per_run"]] == mc.run_seeds(7, 3)
    assert set(data["aggregate"]["first taut (s)"]) == {"mean", "p5", "p95", "n"} and data["package_version"]
    assert (out / "montecarlo.png").stat().st_size > 10_000
    assert "3 runs (0 stopped)" in capsys.readouterr().out
    assert cli.main(["montecarlo", "C1", "--runs", "1", "--spread", "m_b=normal", "--out", str(out)]) == 2
    assert cli.main(["montecarlo", "C1", "--runs", "1", "--spread", "mb:normal:1", "--out", str(out)]) == 2
    assert "expected NAME=normal:STD or NAME=uniform:LO:HI" in capsys.readouterr().err


def test_the_cli_records_no_lanes(tmp_path):
    assert cli.main(["montecarlo", "C1", "--runs", "2", "--duration", "1", "--no-lanes", "--quiet",
                     "--out", str(tmp_path)]) == 0
    data = json.loads((tmp_path / "montecarlo.json").read_text())
    assert (data["lanes"], data["lane_widths"]) == (False, [1])


def test_the_cli_takes_set_and_records_it(tmp_path):
    """--set reaches every run (a longer tether: the same seeds give other metrics; ignored, they would be the
    same to the bit) and montecarlo.json records it."""
    runs = {}
    for name, sets in (("base", []), ("long", ["--set", "parameters.l=9"])):
        assert cli.main(["montecarlo", "C1", "--runs", "2", "--duration", "20", "--out", str(tmp_path / name),
                         "--quiet", *sets]) == 0
        runs[name] = json.loads((tmp_path / name / "montecarlo.json").read_text())
    assert runs["long"]["scenario_file"]["parameters"]["l"] == 9.0 and "l" not in runs["base"]["scenario_file"].get(
        "parameters", {})
    assert [r["seed"] for r in runs["long"]["per_run"]] == [r["seed"] for r in runs["base"]["per_run"]]
    for a, b in zip(runs["long"]["per_run"], runs["base"]["per_run"]):
        assert abs(a["metrics"]["final x_b (m)"] - b["metrics"]["final x_b (m)"]) > 0.05   # C1 at 20 s: -6.63, -6.74 m


def test_dask_missing_is_a_one_line_error(monkeypatch, tmp_path, capsys):
    import builtins
    real = builtins.__import__

    def no_dask(name, *args, **kwargs):
        if name.startswith("dask"):
            raise ImportError(name)
        return real(name, *args, **kwargs)
    monkeypatch.setattr(builtins, "__import__", no_dask)
    assert cli.main(["montecarlo", "C1", "--runs", "1", "--duration", "1", "--dask", "tcp://127.0.0.1:1",
                     "--out", str(tmp_path)]) == 2
    assert capsys.readouterr().err.strip() == "tethered-uav: --dask needs Dask: pip install 'tethered-uav[dask]'"


@pytest.mark.slow
def test_a_local_dask_cluster_gives_the_same_results(base):
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster:
        assert _same(base, mc.run("C1", 6, seed=3, duration=D, batch=4, dask=cluster.scheduler_address))


@pytest.mark.slow
def test_a_batch_lost_on_the_dask_cluster_is_one_line_and_the_runs_before_it_are_kept(base, monkeypatch):
    """A worker that fails the second batch (as a killed one would): DaskLost names its runs; keep has the first."""
    distributed = pytest.importorskip("dask.distributed")
    real = mc.run_batch
    monkeypatch.setattr(mc, "run_batch", lambda b: real(b) if b.seeds[0] == base.seeds[0] else 1 / 0)
    kept = []
    with distributed.LocalCluster(n_workers=1, processes=False, dashboard_address=":0") as cluster:
        with pytest.raises(mc.DaskLost, match=r"runs 5-6 did not come back \(ZeroDivisionError: division by zero\); "
                                              "the runs before them are kept"):
            mc.run("C1", 6, seed=3, duration=D, batch=4, dask=cluster.scheduler_address, keep=kept.append)
    assert len(kept) == 1 and kept[0].runs == 4 and kept[0].requested == 6
    assert kept[0].seeds == base.seeds[:4] and np.array_equal(kept[0].series["T"], base.series["T"][:4])


def test_stopped_runs_are_counted_and_cut_as_simulate_compiled_cuts_them():
    run = mc.run("C1", 2, spreads={"m_u": ("uniform", 15.0, 15.0)}, duration=3.0, lanes=False)   # too heavy to fly
    ref = simulate_compiled(config.load("C1", ["parameters.m_u=15.0"]), seed=run.seeds[0], duration=3.0)
    assert run.stopped == 2 and run.status[0] == ref.status and ref.status.startswith("UAV at or below")
    n = len(ref.table["t"])
    assert np.array_equal(run.series["T"][0, :n], ref.table["T"]) and np.all(np.isnan(run.series["T"][0, n:]))
    assert run.to_json()["stopped"] == 2
    lanes = mc.run("C1", 2, spreads={"m_u": ("uniform", 15.0, 15.0)}, duration=3.0)      # cut at the same period
    assert lanes.status == run.status and np.array_equal(np.isnan(lanes.series["T"]), np.isnan(run.series["T"]))


def test_a_scenario_it_cannot_run_is_refused_not_ignored():
    """The NMPC and path scenarios run stepped; the Monte Carlo's compiled DSVCS loop would ignore them."""
    with pytest.raises(config.ConfigError, match="control = 'nmpc' would be ignored"):
        mc.run(config.load("C2", ["control='nmpc'"]), 2, duration=1.0)
    with pytest.raises(config.ConfigError, match="and a \\[path\\] would be ignored"):
        mc.run("S1_survey", 2, duration=1.0)
