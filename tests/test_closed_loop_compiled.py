"""The compiled closed loop (one CasADi function per control period, rolled out with mapaccum)
against the Python-stepped ``scenarios.simulate``: C1 with noise, sample by sample."""
from __future__ import annotations

import dataclasses
import os
import warnings

import numpy as np
import pytest

from tethered_uav.errors import ConfigError
from tethered_uav.model import compiled
from tethered_uav.model.compiled import CompilerMissingWarning
from tethered_uav.model.generated import generated_dir
from tethered_uav.scenarios import run as scenarios
from tethered_uav.sim import closed_loop as cl
from tethered_uav.sim import plant as plant_module
from tethered_uav.sim.columns import COLUMNS, table


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b) / np.maximum(np.abs(b), 1.0)))


@pytest.fixture(scope="module")
def c1():
    run = scenarios.simulate_compiled("C1", seed=0, noise=True, duration=20.0)
    plant, ctl, res = scenarios.simulate("C1", seed=0, noise=True, duration=20.0)
    return run, plant, ctl, res


def test_c1_states_agree_sample_by_sample(c1):
    run, _, ctl, res = c1
    assert run.status == res.status == "completed"
    X = np.array(res.x[:len(ctl.rows)])
    assert run.rows["x"].shape == X.shape == (1000, 20)
    assert _rel(run.rows["x"], X) < 1e-10          # measured 1.5e-14: the same operations in the same order


def test_c1_table_agrees_column_by_column(c1):
    run, plant, ctl, res = c1
    tab = table(plant, ctl, res)
    assert list(run.table) == COLUMNS
    for c in COLUMNS:
        assert _rel(run.table[c], tab[c]) < 1e-10, c
    for k in ("T_hat", "w"):
        assert _rel(run.rows[k][:, 0], ctl.logged(k)) < 1e-10, k


def test_c1_mode_switches_at_the_same_times(c1):
    run, plant, _, res = c1
    assert [k for _, k in run.switches] == [k for _, k in res.switches]
    assert len(run.switches) >= 3 and run.switches[0][1] == "slack->taut"
    dt = np.abs(np.array([t for t, _ in run.switches]) - np.array([t for t, _ in res.switches]))
    assert dt.max() < 1e-9 < plant.dt                # located identically, well within one substep


def test_a_validity_stop_is_detected_and_truncates_the_run():
    """A UAV heavier than its thrust limit falls into the sea: from z_u = 2.5 m, no sooner than in
    free fall and no later than at the net g - 120 N / 15 kg (plus the 0.05 s motor lag)."""
    run = scenarios.simulate_compiled("C1", seed=0, duration=5.0, params={"m_u": 15.0})
    _, ctl, res = scenarios.simulate("C1", seed=0, duration=5.0, params={"m_u": 15.0})
    prefix = "UAV at or below the sea surface at t = "
    assert run.status == res.status and run.status.startswith(prefix)
    t_stop = float(run.status[len(prefix):].split()[0])
    assert np.sqrt(2 * 2.5 / 9.81) < t_stop < np.sqrt(2 * 2.5 / (9.81 - 120 / 15)) + 0.05
    assert len(run.table["t"]) == len(ctl.rows) == int(t_stop / 0.02) + 1
    assert _rel(run.rows["x"], np.array(res.x[:len(ctl.rows)])) < 1e-10


def test_without_a_compiler_the_virtual_machine_gives_the_same_rollout(monkeypatch):
    plant, ctl, x0, hover, _ = scenarios.setup(scenarios.scenario("C1"), seed=0, duration=1.0)
    step = cl.build_step(plant, ctl)
    chunk = cl.compile_rollout(step)
    assert chunk.is_a("External")
    compiled = cl.rollout(chunk, plant, ctl, x0, hover, 1.0)
    monkeypatch.setenv("CC", "no-such-compiler")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        vm = cl.compile_rollout(step)
    assert not vm.is_a("External") and any(issubclass(w.category, CompilerMissingWarning) for w in caught)
    for a, b in zip(cl.rollout(vm, plant, ctl, x0, hover, 1.0), compiled):
        assert _rel(a, b) < 1e-12


@pytest.mark.slow
@pytest.mark.parametrize("name", ["C1", "C2"])
def test_the_closed_loops_level_changes_its_compile_not_its_run(name, monkeypatch):
    """``make test`` compiles the closed loops at -O0 ($TETHERED_UAV_ROLLOUT_OPT, which the results JSON records):
    that level (-O1 where the variable is unset) and the -O3 build a run gets by default give the same whole run,
    every column to 1e-9 (measured 3e-12 at -O1 and at -O0: the same operations, scheduled apart)."""
    suite = os.environ.get(plant_module.ROLLOUT_OPT) or "-O1"
    assert suite != "-O3"
    runs = {}
    for level in (suite, "-O3"):
        monkeypatch.setenv(plant_module.ROLLOUT_OPT, level)
        run = scenarios.run(scenarios.scenario(name))
        assert run.meta["rollout_opt"] == level and run.meta["status"] == "completed"
        runs[level] = run.columns
    monkeypatch.delenv(plant_module.ROLLOUT_OPT)
    assert scenarios.run(scenarios.scenario(name), duration=0.1).meta["rollout_opt"] == "-O3"     # the default
    for c in COLUMNS:
        assert _rel(runs[suite][c], runs["-O3"][c]) < 1e-9, c


def test_a_bad_level_for_the_closed_loop_is_one_clear_error(monkeypatch):
    monkeypatch.setenv(plant_module.ROLLOUT_OPT, "-O9")
    with pytest.raises(ConfigError, match=r"\$TETHERED_UAV_ROLLOUT_OPT = '-O9' is not one of -O0, -O1"):
        scenarios.simulate_compiled("C1", duration=1.0)


def test_a_run_seen_before_loads_its_closed_loop_without_building_it(tmp_path, monkeypatch):
    """simulate_compiled remembers its rollout's library under what built it (``run.memo``): the same run again
    builds no closed loop and gives the same rows, bit for bit; a run of other arguments builds its own."""
    monkeypatch.setenv(compiled.MEMO, "on")
    first = scenarios.simulate_compiled("C1", seed=0, duration=1.0, cache_dir=tmp_path)
    built = []
    real = cl.build_step
    monkeypatch.setattr(cl, "build_step", lambda *a: built.append(a) or real(*a))
    again = scenarios.simulate_compiled("C1", seed=0, duration=1.0, cache_dir=tmp_path)
    assert not built and all(np.array_equal(again.rows[k], first.rows[k]) for k in first.rows)
    for other in ({"seed": 1}, {"params": {"m_u": 15.0}}):
        scenarios.simulate_compiled("C1", **{"seed": 0, "duration": 1.0, **other}, cache_dir=tmp_path)
    assert len(built) == 2
    monkeypatch.delenv(compiled.MEMO)                   # Python code's default: built every time
    scenarios.simulate_compiled("C1", seed=0, duration=1.0, cache_dir=tmp_path)
    assert len(built) == 3


def test_a_runs_memo_names_its_code_its_scenario_and_the_files_it_reads(tmp_path):
    sc = scenarios.scenario("C1")
    memo = scenarios.memo(sc, 0, None, 1.0, None)
    assert memo == scenarios.memo(scenarios.scenario("C1"), 0, None, 1.0, None)          # stable
    assert compiled.memo_stamp(scenarios.PACKAGE, generated_dir()) in memo and "'C1'" in memo
    assert memo != scenarios.memo(sc, 0, None, 2.0, None) != scenarios.memo(scenarios.scenario("C2"), 0, None, 1.0, None)
    log = tmp_path / "errors.csv"
    log.write_text("t\n0\n")
    named = dataclasses.replace(sc, settings={**sc.settings, "sensors": {**sc.settings["sensors"], "replay": str(log)}})
    before = scenarios.memo(named, 0, None, 1.0, None)
    os.utime(log, ns=(1, 10 ** 18))
    assert str(log) in before and scenarios.memo(named, 0, None, 1.0, None) != before
