"""Section 4.4's grid: every case runs to its end (195 s), through the buoy's exits from the water
in E3 and E5, one results file each, and the waves' added drift relative to the current-only case
grows E3 < E5 < E7 at the end, as the paper reports (Fig. 8)."""
from __future__ import annotations

import json
import re

import numpy as np
import pytest

from tethered_uav import cli
from tethered_uav.io import compare


@pytest.mark.slow
def test_sweep_writes_every_case_and_reproduces_the_drift_ordering(tmp_path):
    assert cli.main(["sweep", "--out", str(tmp_path), "--quiet", "--no-run-figures"]) == 0
    summary = json.loads((tmp_path / "sweep.json").read_text())
    runs = {f"E{i}": compare.load_csv(tmp_path / f"E{i}.csv") for i in range(1, 8)}
    for name, cols in runs.items():
        meta = json.loads((tmp_path / f"{name}.json").read_text())
        assert meta["status"] == "completed" and meta["scenario"] == name
        assert meta["system"] == ("S2" if name in ("E6", "E7") else "S1")
        assert cols["t"][-1] > 194.9
        assert meta["excursions"] == summary["excursions"][name]
        assert meta["excursions"]["water_exits"] >= (1 if name in ("E3", "E5") else 0)
    assert (tmp_path / "trajectories.png").stat().st_size > 10_000
    assert not list(tmp_path.glob("E*_*.p*")), "--no-run-figures drew a run's figures"   # drawn by test_figures
    end = {n: np.array([c["x_b"][-1], c["y_b"][-1]]) for n, c in runs.items()}
    added = [np.linalg.norm(end[w] - end[c]) for w, c in (("E3", "E2"), ("E5", "E4"), ("E7", "E6"))]
    assert added[0] < added[1] < added[2]
    recorded = summary["added_drift_m"]
    np.testing.assert_allclose([recorded[k] for k in ("E3", "E5", "E7")], added, rtol=1e-6)
    # without current, the buoy circles near its start; with a current it drifts downstream
    assert np.linalg.norm(end["E2"] - end["E1"]) > 20


def test_a_local_dask_cluster_gives_the_same_sweep(tmp_path):
    """The cases on the workers of a Dask cluster (two processes): every results file and sweep.json the same
    bytes as from one local process."""
    distributed = pytest.importorskip("dask.distributed")
    args = ["--duration", "3", "--quiet", "--no-run-figures"]
    assert cli.main(["sweep", "--out", str(tmp_path / "local"), "--jobs", "1", *args]) == 0
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster:
        assert cli.main(["sweep", "--out", str(tmp_path / "dask"), "--dask", cluster.scheduler_address, *args]) == 0
    names = sorted(p.name for p in (tmp_path / "local").iterdir() if p.suffix in (".csv", ".json"))
    assert len(names) == 15 and names == sorted(p.name for p in (tmp_path / "dask").iterdir() if p.suffix in (".csv", ".json"))
    for name in names:
        assert (tmp_path / "local" / name).read_bytes() == (tmp_path / "dask" / name).read_bytes(), name


def test_a_case_lost_on_the_dask_cluster_is_one_line_and_the_cases_before_it_are_written(tmp_path, monkeypatch, capsys):
    distributed = pytest.importorskip("dask.distributed")
    from tethered_uav.scenarios import sweep
    case = sweep.case

    def failing(name, **kwargs):
        if name == "E3":
            raise ZeroDivisionError("division by zero")
        return case(name, **kwargs)
    monkeypatch.setattr(sweep, "case", failing)
    out = tmp_path / "dask"
    with distributed.LocalCluster(n_workers=1, processes=False, dashboard_address=":0") as cluster:
        code = cli.main(["sweep", "--out", str(out), "--dask", cluster.scheduler_address, "--duration", "1", "--quiet",
                         "--no-run-figures"])
    assert code == 2
    assert capsys.readouterr().err.strip() == (f"tethered-uav: --dask {cluster.scheduler_address}: case E3 did not come "
                                               "back (ZeroDivisionError: division by zero); the cases before it are written")
    assert sorted(p.name for p in out.iterdir()) == ["E1.csv", "E1.json", "E2.csv", "E2.json"]


def test_a_parameter_study_on_a_dask_cluster_is_the_same_as_here():
    """tu.run_many: C1 with three tether lengths, here and on a Dask cluster of two processes: the same columns
    and metadata, in the items' order, and each the same as its own tu.run."""
    distributed = pytest.importorskip("dask.distributed")
    import tethered_uav as tu
    study = [{"scenario": "C1", "duration": 3.0, "set": [f"parameters.l={l}"], "seed": 1} for l in (6.0, 7.0, 8.0)]
    here = tu.run_many(study)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster:
        there = tu.run_many(study, dask=cluster.scheduler_address)
    assert [r.meta["parameters"]["l"] for r in there] == [6.0, 7.0, 8.0]
    alone = tu.run("C1", duration=3.0, set=["parameters.l=7.0"], seed=1)
    for a, b in zip(here, there):
        assert a.meta == b.meta and list(a.columns) == list(b.columns)
        for k in a.columns:
            np.testing.assert_array_equal(a[k], b[k])
    for k in alone.columns:
        np.testing.assert_array_equal(here[1][k], alone[k])


@pytest.mark.parametrize(("runs", "message"), [
    ([{"scenario": "C1", "set": ["parameters.l=-1"]}], "parameters.l"),
    ([{"scenario": "C1", "speed": 3}], "argument runs[0]: 'speed' is not an argument of run()"),
    (["C1"], "argument runs[0]: expected a dict of run()'s keyword arguments"),
])
def test_a_bad_item_of_a_study_is_refused_before_anything_runs(runs, message):
    import tethered_uav as tu
    with pytest.raises(tu.TetheredUAVError, match=re.escape(message)):
        tu.run_many(runs)


def test_a_run_lost_on_the_dask_cluster_keeps_the_runs_before_it(monkeypatch):
    distributed = pytest.importorskip("dask.distributed")
    from tethered_uav import api
    one = api._one
    monkeypatch.setattr(api, "_one", lambda kw: one(kw) if kw["seed"] != 2 else 1 / 0)
    study = [{"scenario": "C1", "duration": 1.0, "seed": s} for s in (1, 2, 3)]
    with distributed.LocalCluster(n_workers=1, processes=False, dashboard_address=":0") as cluster:
        with pytest.raises(api.cluster.DaskLost, match=re.escape("run 1 (C1) did not come back (ZeroDivisionError")) as err:
            api.run_many(study, dask=cluster.scheduler_address)
    assert [r.meta["seed"] for r in err.value.done] == [1]
