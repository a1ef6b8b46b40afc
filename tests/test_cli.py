"""The command-line tool: a short run writes the reference's columns and the metadata; bad input
gives one clear line and exit code 2."""
from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tethered_uav import cli
from tethered_uav.io import compare
from tethered_uav.model import compiled
from tethered_uav.sim.columns import COLUMNS

REFERENCE = Path(__file__).resolve().parents[2] / "shared" / "reference" / "C1.csv"


def test_run_writes_reference_columns_and_metadata(tmp_path, capsys):
    assert cli.main(["run", "C1", "--out", str(tmp_path), "--duration", "2", "--seed", "7", "--quiet"]) == 0
    with (tmp_path / "C1.csv").open() as fh:
        header = next(csv.reader(fh))
    with REFERENCE.open() as fh:
        assert header == next(csv.reader(fh)) + ["airborne", "T_hat"] == COLUMNS     # the reference's, then ours
    data = compare.load_csv(tmp_path / "C1.csv")
    assert np.allclose(np.diff(data["t"]), 0.02)                       # 50 Hz
    assert abs(data["z_b"][0] - 0.0625) < 1e-6                         # paper frame, floating draft
    assert abs(data["xdot_b"][0] + 1.0) < 1e-9                         # drifting with the current
    meta = json.loads((tmp_path / "C1.json").read_text())
    assert meta["scenario"] == "C1" and meta["seed"] == 7 and meta["status"] == "completed"
    assert meta["package_version"] and meta["parameters"]["l"] == 7.0
    assert capsys.readouterr().out == ""


def test_same_seed_same_results_other_seed_differs(tmp_path):
    for name, seed in (("a", 1), ("b", 1), ("c", 2)):
        assert cli.main(["run", "C1", "--out", str(tmp_path / name), "--duration", "1", "--seed", str(seed),
                         "--quiet"]) == 0
    a, b, c = ((tmp_path / n / "C1.csv").read_text() for n in "abc")
    assert a == b and a != c


BAD_TOML = "BAD_TOML"


@pytest.mark.parametrize("argv, message", [
    (["run", "C9"], "unknown scenario 'C9'"),
    (["run", BAD_TOML], "malformed TOML"),
    (["run", "C1", "--set", "parameters.lx=3"], "unknown key 'lx' (did you mean 'l'?)"),
    (["run", "C1", "--set", "schedule.u_b=3"], "unknown key 'u_b'"),
    (["run", "C1", "--set", "parameters.l.x=3"], "'l' is a value, not a table"),
    (["run", "C1", "--set", "paramters.l=3"], "unknown key 'paramters' (did you mean 'parameters'?)"),
    (["run", "C1", "--set", "parameters.l=abc"], "parameters.l: expected a finite number of m in (0, 100], got 'abc'"),
    (["run", "C1", "--set", "noise=3"], "noise: expected bool, got 3"),
    (["run", "C1", "--set", "parameters.m_b=60"], "a buoy heavier than the water it displaces sinks"),
    (["run", "C1", "--set", "system=S3"], "system 'S3' is unknown"),
    (["run", "C1", "--config", "/nonexistent.toml"], "no such scenario file"),
    (["run", "C1", "--set", "nmpc.qp_solver=foo"], "C1.toml: nmpc.qp_solver 'foo' is unknown"),   # not the controller
    (["run", "C1", "--set", "nmpc.N=1"], "C1.toml: nmpc.N: expected an integer in [2, 100], got 1"),   # not in charge, checked
    (["run", "S1_survey", "--set", "path.lookahead=0"], "path.lookahead: expected a finite number of m in (0, 1000], got 0"),
    (["run", "S1_survey", "--set", "path.k_i=-1"], "path.k_i: expected a finite number in [0, 10], got -1"),
    (["run", "C2", "--set", "nmpc.hang_margin=1"], "C2.toml: nmpc.hang_margin: expected a finite number in [0, 1), got 1"),
    (["run", "C2", "--set", "nmpc.weights.u_b=-3"], "C2.toml: nmpc.weights.u_b: expected a finite number in [0, 1e+06], got -3"),
    (["run", "C2", "--set", "hydro=bem", "--set", "parameters.m_b=14"],
     "hydro = 'bem': the committed BEM table of system 'table1' is for m_b = 12.5, the run has 14; compute the table "
     "of this hull with `tethered-uav hydro`"),
    (["run", "C2", "--set", "hydro=strip"], "C2.toml: hydro 'strip' is unknown (known: table1, bem)"),
    (["sweep", "--jobs", "2", "--dask", "tcp://127.0.0.1:1"], "sweep --jobs: the number of local processes; with "
     "--dask the cluster's workers run the cases, so it would be ignored"),
    (["figures", "/nonexistent-folder"], "no runs"),
    (["compare", "C1", "--reference", "/nonexistent.csv"], "compare C1: no run of C1 in out (out/C1.csv not found); "
     "`tethered-uav run C1 --out out` writes one"),
])
def test_bad_input_gives_one_clear_line_and_exit_2(argv, message, capsys, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "X"\nduration = [\n')
    assert cli.main([str(bad) if a == BAD_TOML else a for a in argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("tethered-uav: ") and message in err[0]


def test_compare_prints_both_columns_and_writes_a_figure(tmp_path, capsys):
    assert cli.main(["run", "C1", "--out", str(tmp_path), "--duration", "2", "--quiet"]) == 0
    assert cli.main(["compare", "C1", "--reference", str(REFERENCE), "--run", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "| metric | ours | reference |" in out and "buoy path (m)" in out
    assert (tmp_path / "C1_compare.png").stat().st_size > 10_000
    # a 2 s run reaches neither the taut tether nor the [30, 100] s window: those cells say so, not "nan"
    assert "| first taut (s) | — | 12.560 |" in out and "| tension mean (N) | — | 34.714 |" in out
    assert "nan" not in out.lower() and out.count(compare.NOT_REACHED_NOTE) == 1
    assert cli.main(["compare", "C1", "--run", str(tmp_path)]) == 0              # no reference: side by side
    out = capsys.readouterr().out
    assert "nan" not in out.lower() and "| first taut (s) | — |" in out and compare.NOT_REACHED_NOTE in out
    # written without a reference: the runs over each other in one figure, and each run's metadata
    (tmp_path / "b").mkdir()
    assert cli.main(["run", "C1", "--out", str(tmp_path / "b"), "--duration", "2", "--quiet", "--seed", "3"]) == 0
    doc = tmp_path / "w" / "F.md"
    doc.parent.mkdir()
    assert cli.main(["compare", "C1", "--run", str(tmp_path), "--run", str(tmp_path / "b"), "--write", str(doc)]) == 0
    text = doc.read_text()
    assert (doc.parent / "docs" / "C1_compare.png").stat().st_size > 10_000 and "![overlay](docs/C1_compare.png)" in text
    assert text.count("<summary>run metadata</summary>") == 2 and '"seed": 3' in text


def test_reference_metrics_match_its_readme():
    m = compare.metrics(compare.load_csv(REFERENCE, compare.Z_OFFSET_REFERENCE))
    assert abs(m["RMS u_b - u_b_ref (m/s)"] - 0.024) < 0.001
    assert abs(m["tension mean (N)"] - 34.7) < 0.05
    assert abs(m["buoy path (m)"] - 529) < 1
    assert abs(m["final x_b (m)"] - 149.2) < 0.1 and abs(m["final y_b (m)"] + 125.2) < 0.1


def test_a_strict_run_stops_at_the_first_exit_with_exit_3_and_keeps_its_data(tmp_path, capsys):
    """C2 with its wave doubled to 1.5 m: the slack buoy's 6 cm draft rides out of the water on
    the first crest (fly-over, (32)). With --strict the run stops there (exit 3, one line, data
    written); without, it goes on past it and records that exit first among its excursions (in this
    sea the UAV itself meets a crest a few seconds later, a stop of its own). The scenario is a
    TOML file, with the C2 name kept."""
    from tethered_uav.scenarios.config import FILES
    big = tmp_path / "big.toml"
    big.write_text((FILES / "C2.toml").read_text().replace("A = 0.75", "A = 1.5"))
    strict, free = tmp_path / "strict", tmp_path / "free"
    assert cli.main(["run", str(big), "--out", str(strict), "--duration", "70", "--quiet", "--strict"]) == 3
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "buoy lifted clear of the water" in err[0]
    data = compare.load_csv(strict / "C2.csv")
    assert 0.5 < data["t"][-1] < 70.0 and len(data["t"]) > 25
    meta = json.loads((strict / "C2.json").read_text())
    assert meta["status"].startswith("buoy lifted clear") and meta["strict"] is True
    t_stop = float(meta["status"].split("t = ")[1].split(" s")[0])
    code = cli.main(["run", str(big), "--out", str(free), "--duration", "70"])
    out = capsys.readouterr().out.strip().splitlines()
    assert len(out) == 1 and "; buoy left the water" in out[0]
    free_meta = json.loads((free / "C2.json").read_text())
    assert not free_meta["status"].startswith("buoy lifted clear") and free_meta["strict"] is False
    assert code == (0 if free_meta["status"] == "completed" else 3)
    exc = free_meta["excursions"]
    assert exc["water_exits"] >= 1 and exc["exit_times_s"][0] == pytest.approx(t_stop, abs=1e-3)
    cols = compare.load_csv(free / "C2.csv")
    assert cols["t"][-1] > t_stop + 1.0 and cols["airborne"].max() == 1.0


def test_list_names_every_scenario_and_system(capsys):
    assert cli.main(["list"]) == 0
    out = capsys.readouterr().out
    for name in ("C1", "C2", "E1", "E2", "E3", "E4", "E5", "E6", "E7", "table1", "S1", "S2"):
        assert f"  {name} " in out
    assert "l = 15, m_b = 16" in out


def test_set_and_config_reach_the_plant_and_the_results_file(tmp_path):
    extra = tmp_path / "extra.toml"
    extra.write_text("[parameters]\nm_u = 5.5\n[schedule]\nu_b_setpoint = 4.0\n")
    argv = ["run", "C1", "--out", str(tmp_path), "--duration", "1", "--quiet", "--config", str(extra),
            "--set", "parameters.l=8", "--system", "S1", "--set", "seed=5"]
    assert cli.main(argv) == 0
    meta = json.loads((tmp_path / "C1.json").read_text())
    # S1 sets l = 10 and m_b = 16; --set l = 8 comes after it; --config gives m_u
    assert meta["parameters"]["l"] == 8.0 and meta["parameters"]["m_b"] == 16.0 and meta["parameters"]["m_u"] == 5.5
    assert meta["system"] == "S1" and meta["seed"] == 5
    assert meta["scenario_file"]["schedule"]["u_b_setpoint"] == 4.0


def _entry(tmp_path: Path, *argv: str, before: str = "", env: dict | None = None) -> subprocess.CompletedProcess:
    """The ``tethered-uav`` program (``cli.entry``) in a process of its own, after the Python ``before``."""
    code = f"import sys\n{before}\nfrom tethered_uav.cli import entry\nentry()"
    return subprocess.run([sys.executable, "-c", code, *argv], capture_output=True, text=True, cwd=tmp_path,
                          timeout=300, env=env)


def test_the_program_ends_with_its_exit_code_and_all_it_wrote(tmp_path):
    done = _entry(tmp_path, "run", "C1", "--out", "res", "--duration", "1")
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith("C1: completed;") and done.stdout.endswith(".json\n")   # flushed, to the last line
    assert (tmp_path / "res" / "C1.csv").is_file() and (tmp_path / "res" / "C1.json").is_file()
    listed = _entry(tmp_path, "list")                    # longer output into a pipe, all of it
    assert listed.returncode == 0 and listed.stdout.count("\n") > 9 and "E7" in listed.stdout
    bad = _entry(tmp_path, "run", "C9", "--out", "res")
    assert bad.returncode == 2 and bad.stderr.startswith("tethered-uav") and "C9" in bad.stderr


def test_the_program_leaves_nothing_undone_at_its_end(tmp_path):
    """The quick end keeps what a usual one does: exit handlers run, and a thread still running is waited for."""
    before = ("import atexit, threading, time, pathlib\n"
              "atexit.register(lambda: pathlib.Path('handler').write_text('ran'))\n"
              "threading.Thread(target=lambda: (time.sleep(0.5), pathlib.Path('thread').write_text('done'))).start()")
    done = _entry(tmp_path, "list", before=before)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "thread").read_text() == "done" and (tmp_path / "handler").read_text() == "ran"
    done = _entry(tmp_path / "..", "list", before=before.rsplit("\n", 1)[0].replace("'handler'", f"'{tmp_path}/h2'"))
    assert done.returncode == 0 and (tmp_path / "h2").read_text() == "ran"     # the quick way (no thread) too


def test_the_program_remembers_its_runs_closed_loop(tmp_path):
    """``tethered-uav`` finds a run's closed loop by its memo (``compiled.remembered``) unless told otherwise."""
    env = {k: v for k, v in os.environ.items() if k != compiled.MEMO}
    for memo, kept in (("off", 0), (None, 1)):
        cache = tmp_path / f"cache-{memo}"
        argv = ("run", "C1", "--out", f"res-{memo}", "--duration", "0.1", "--quiet")
        done = _entry(tmp_path, *argv, env={**env, "TETHERED_UAV_CACHE": str(cache), **({compiled.MEMO: memo} if memo else {})})
        assert done.returncode == 0, done.stderr
        assert len(list(cache.glob("memo/*.json"))) == kept, memo
        assert json.loads((tmp_path / f"res-{memo}" / "C1.json").read_text())["memo"] == (memo or "on")
    bad = _entry(tmp_path, "run", "C1", "--out", "res-bad", "--duration", "0.1", env={**env, compiled.MEMO: "always"})
    assert bad.returncode == 2 and bad.stderr == ("tethered-uav: $TETHERED_UAV_MEMO = 'always' is not one of on, off, "
                                                  "check\n")
