"""Hostile but realistic input to the command line and the API (issue 17): every bad value, file
or place gives exit 2 and one line naming the option, file or key; nothing is simulated or
written when the input is found bad before the run; readers say what is wrong with a file;
a run with a non-finite value and any stopped Monte Carlo run give exit 3."""
from __future__ import annotations

import csv
import json
import os
import shutil
import time
from pathlib import Path

import numpy as np
import pytest

import tethered_uav as tu
from tethered_uav import cli
from tethered_uav.control import references
from tethered_uav.errors import OutputError, ResultsFileError, TetheredUAVError
from tethered_uav.io.results import RunResult
from tethered_uav.model.parameters import ParameterError
from tethered_uav.scenarios import cluster, config, montecarlo, outcome, ranges

REFERENCE = Path(__file__).resolve().parents[2] / "shared" / "reference" / "C1.csv"
UNWRITABLE = "/proc/tethered-uav-test"          # even root cannot create files in /proc


def main(argv: list[str], capsys) -> tuple[int, list[str], str]:
    """cli.main's exit code (argparse's too), stderr lines and stdout."""
    try:
        code = cli.main([str(a) for a in argv])
    except SystemExit as exit_:
        code = exit_.code
    captured = capsys.readouterr()
    return code, captured.err.strip().splitlines(), captured.out


def files(folder: Path) -> dict[str, bytes]:
    """Every file under folder (hidden ones too) with its content; {} if there is no folder."""
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()} \
        if folder.exists() else {}


def assert_one_line(code: int, err: list[str], expected_code: int, *fragments: str) -> None:
    assert code == expected_code, err
    assert len(err) == 1, err
    assert err[0].startswith("tethered-uav"), err
    assert "Traceback" not in err[0]
    for f in fragments:
        assert f in err[0], (f, err[0])


@pytest.fixture(scope="module")
def c1_run(tmp_path_factory) -> Path:
    """A folder with a real 1 s run of C1 (C1.csv, C1.json)."""
    out = tmp_path_factory.mktemp("c1")
    assert cli.main(["run", "C1", "--duration", "1", "--out", str(out), "--quiet"]) == 0
    return out


# ---- numbers that skip validation -----------------------------------------------------------------

NUMBERS = [
    (["run", "C1", "--duration", "-5"], "argument --duration"),
    (["run", "C1", "--duration", "0"], "argument --duration"),
    (["run", "C1", "--duration", "inf"], "argument --duration"),
    (["run", "C1", "--duration", "nan"], "argument --duration"),
    (["run", "C1", "--duration", "1e9"], "argument --duration"),        # 373 GiB
    (["run", "C1", "--duration", "ten"], "argument --duration"),
    (["run", "C1", "--seed", "-1"], "argument --seed"),
    (["run", "C1", "--seed", "1.5"], "argument --seed"),
    (["montecarlo", "C1", "--runs", "0"], "argument --runs"),
    (["montecarlo", "C1", "--runs", "-3"], "argument --runs"),
    (["montecarlo", "C1", "--runs", "2", "--workers", "0"], "argument --workers"),
    (["montecarlo", "C1", "--runs", "2", "--workers", "-2"], "argument --workers"),
    (["montecarlo", "C1", "--runs", "2", "--duration", "-1"], "argument --duration"),
    (["montecarlo", "C1", "--runs", "1000000", "--duration", "10000"], "argument runs"),   # memory
    (["montecarlo", "C1", "--runs", "2", "--spread", "m_b=normal"], "spread of 'm_b'"),
    (["montecarlo", "C1", "--runs", "2", "--spread", "m_b=normal:x"], "--spread"),
    (["sweep", "--jobs", "0"], "argument --jobs"),
    (["sweep", "--duration", "inf"], "argument --duration"),
    (["figures", "RUN", "--fps", "0"], "argument --fps"),
    (["figures", "RUN", "--speedup", "-1"], "argument --speedup"),
    (["figures", "RUN", "--clip", "50", "10"], "--clip"),
    (["figures", "RUN", "--clip", "-5", "10"], "argument --clip"),
    (["trim", "--u-b", "inf", "--alpha", "45"], "argument --u-b"),
    (["trim", "--u-b", "3", "--alpha", "nan"], "argument --alpha"),
]


@pytest.mark.parametrize("argv, fragment", NUMBERS, ids=[" ".join(a) for a, _ in NUMBERS])
def test_bad_numbers(argv, fragment, tmp_path, c1_run, capsys):
    out = tmp_path / "out"
    argv = [c1_run if a == "RUN" else a for a in argv]
    if argv[0] in ("run", "montecarlo", "sweep"):
        argv += ["--out", out]
    before = files(c1_run)
    code, err, stdout = main(argv, capsys)
    assert_one_line(code, err, 2, fragment)
    assert not out.exists() and files(c1_run) == before and stdout == ""


SETS = [
    ("duration=-1", "duration"), ("duration=1e9", "duration"), ("duration=inf", "duration"),
    ("duration=nan", "duration"), ("duration=true", "duration"), ("seed=-1", "seed"), ("seed=1.5", "seed"),
    ('noise="no"', "noise"), ("noise=1", "noise"),
    ('name="../x"', "name"), ('name=""', "name"), ('name=".hidden"', "name"), ('name="a/b"', "name"),
    ("name=3", "name"), ('name="x' + "y" * 80 + '"', "name"),
    ("description=3", "description"), ("system=3", "system"), ("coupling=fast", "coupling"),
    ("schedule.u_filter=[0,1]", "schedule.u_filter order"), ("schedule.u_filter=[3,-1]", "schedule.u_filter omega_n"),
    ("schedule.u_filter=[3,1,0]", "schedule.u_filter zeta"), ("schedule.u_filter=[3.5,1]", "schedule.u_filter order"),
    ("schedule.u_filter=[3]", "schedule.u_filter"), ("schedule.u_filter=[true,1]", "schedule.u_filter order"),
    ("schedule.u_b_setpoint=inf", "schedule.u_b_setpoint"),
    ("environment.waves=[{A=-1,T=5,psi=0,sigma=0}]", "environment.waves[0].A"),
    ("environment.waves=[{A=1,T=0,psi=0,sigma=0}]", "environment.waves[0].T"),
    ("environment.waves=[{A=1,T=5}]", "environment.waves[0]: missing psi, sigma"),
    ("environment.waves=3", "environment.waves"),
    ("environment.waves=[" + ",".join(["{A=1,T=5,psi=0,sigma=0}"] * 9) + "]", "environment.waves: 9 waves"),
    ("environment.current_speed=-1", "environment.current_speed"), ("environment.wind=[1]", "environment.wind"),
    ("parameters.l=inf", "parameters.l"), ("parameters.l=nan", "parameters.l"),
    ("parameters.l=-7", "parameters.l: expected a finite number of m in (0, 100], got -7"),
    ("parameters=3", "parameters"), ("parameters.l", "--set 'parameters.l'"), ("=3", "--set '=3'"),
]


@pytest.mark.parametrize("assignment, fragment", SETS, ids=[s for s, _ in SETS])
def test_bad_set_values(assignment, fragment, tmp_path, capsys):
    out = tmp_path / "out"
    code, err, stdout = main(["run", "C1", "--duration", "1", "--out", out, "--set", assignment], capsys)
    assert_one_line(code, err, 2, fragment)
    assert not out.exists() and stdout == ""


def test_set_errors_are_the_api_errors(capsys):
    """The API raises TetheredUAVError with the very line the command line prints."""
    for assignment in ("parameters.l=abc", 'name="../x"', "schedule.u_filter=[3,0]", "parameters.m_b=60"):
        with pytest.raises(TetheredUAVError) as caught:
            tu.run("C1", duration=1, set=[assignment])
        code, err, _ = main(["run", "C1", "--duration", "1", "--set", assignment, "--out", "/nonexistent"], capsys)
        assert code == 2 and err == [f"tethered-uav: {caught.value}"]


# ---- files and places ------------------------------------------------------------------------------

def test_bad_scenario_and_config_files(tmp_path, capsys):
    folder, dir_toml = tmp_path / "folder", tmp_path / "dir.toml"
    folder.mkdir()
    dir_toml.mkdir()
    latin1, empty, half = tmp_path / "latin1.toml", tmp_path / "empty.toml", tmp_path / "half.toml"
    latin1.write_bytes('name = "C\xe9"\nduration = 1\n'.encode("latin-1"))
    empty.write_text("")
    half.write_text('name = "X"\n')
    (tmp_path / "file").write_text("x")
    out = tmp_path / "out"
    cases = [
        (["run", folder], f"{folder}: is a folder"),
        (["run", dir_toml], f"{dir_toml}: is a folder"),
        (["run", "C1", "--config", folder], f"{folder}: cannot read the scenario file"),
        (["run", "C1", "--config", tmp_path / "file" / "x.toml"], "x.toml: cannot read the scenario file"),
        (["run", latin1], f"{latin1}: not UTF-8 text (byte 0xe9"),
        (["run", "C1", "--config", latin1], f"{latin1}: not UTF-8"),
        (["run", empty], f"{empty}: missing key 'name'"),
        (["run", half], f"{half}: missing key 'duration'"),
        (["montecarlo", folder, "--runs", "2"], f"{folder}: is a folder"),
    ]
    for argv, fragment in cases:
        code, err, _ = main([*argv, "--out", out], capsys)
        assert_one_line(code, err, 2, fragment)
    assert not out.exists()


def test_bad_output_places_are_found_before_the_run(tmp_path, capsys):
    a_file = tmp_path / "a_file"
    a_file.write_text("keep me")
    for out, fragment in [(a_file, f"--out {a_file}: it is a file"), (a_file / "sub", f"{a_file} is a file"),
                          (UNWRITABLE, f"--out {UNWRITABLE}: cannot write")]:
        t0 = time.perf_counter()
        for argv in (["run", "C1", "--duration", "1000"], ["montecarlo", "C1", "--runs", "1000", "--duration", "100"],
                     ["sweep"]):
            code, err, _ = main([*argv, "--out", out], capsys)
            assert_one_line(code, err, 2, fragment)
        assert time.perf_counter() - t0 < 5.0          # found before simulating (1000 s would take seconds)
    assert a_file.read_text() == "keep me"


def test_compare_bad_places_and_files(tmp_path, c1_run, capsys):
    before = files(c1_run)
    docs = tmp_path / "docs"
    cut, missing, word, header = (tmp_path / n for n in ("cut.csv", "missing.csv", "word.csv", "header.csv"))
    text = REFERENCE.read_text()
    cut.write_text(text[:len(text) // 2])                       # cut mid-row
    with REFERENCE.open() as fh:
        rows = list(csv.reader(fh))
    with missing.open("w", newline="") as fh:
        csv.writer(fh).writerows([r[:-3] for r in rows])       # the last three columns gone
    with word.open("w", newline="") as fh:
        csv.writer(fh).writerows([*rows[:5], [*rows[5][:3], "abc", *rows[5][4:]], *rows[6:]])
    header.write_text(text.splitlines()[0] + "\n")
    ref = ["--reference", REFERENCE]
    cases = [
        (["compare", "C1", *ref, "--run", c1_run, "--write", UNWRITABLE + "/FIDELITY.md"], "--write"),
        (["compare", "C1", *ref, "--run", c1_run, "--write", tmp_path], f"--write {tmp_path}: is a folder"),
        (["compare", "C1", *ref, "--run", UNWRITABLE], f"--run {UNWRITABLE}: cannot write"),
        (["compare", "C1", "--reference", tmp_path, "--run", c1_run], f"{tmp_path}: cannot read: Is a directory"),
        (["compare", "C1", "--reference", tmp_path / "none.csv", "--run", c1_run], "none.csv: cannot read: No such file"),
        (["compare", "C1", "--reference", cut, "--run", c1_run], f"{cut}: data row"),
        (["compare", "C1", "--reference", missing, "--run", c1_run], f"{missing}: missing column(s)"),
        (["compare", "C1", "--reference", word, "--run", c1_run], f"{word}: data row 5, column z_b: 'abc' is not"),
        (["compare", "C1", "--reference", header, "--run", c1_run], f"{header}: no data rows"),
        (["compare", "C2", *ref, "--run", c1_run], f"compare C2: no run of C2 in {c1_run} ({c1_run}/C2.csv not found); "
                                                    f"`tethered-uav run C2 --out {c1_run}` writes one"),
        (["compare", c1_run], f"{c1_run} is a folder: give the scenario's name first and the folder as --run {c1_run}"),
    ]
    for argv, fragment in cases:
        code, err, stdout = main(argv, capsys)
        assert_one_line(code, err, 2, fragment)
        assert stdout == ""                                  # nothing printed or drawn before the error
    assert files(c1_run) == before and not docs.exists()


def _broken_runs(c1_run: Path, tmp_path: Path) -> dict[str, tuple[Path, str]]:
    """Copies of a good run, each broken one way, and the fragment its error names."""
    out = {}
    csv_text, meta_text = (c1_run / "C1.csv").read_text(), (c1_run / "C1.json").read_text()
    lines = csv_text.splitlines(keepends=True)
    broken = {
        "cut mid-row": (csv_text[:len(csv_text) - 40], meta_text, "data row 50 has"),
        "cut at a row": ("".join(lines[:-5]), meta_text, "45 rows, but C1.json records 50"),
        "edited value": (csv_text.replace(lines[10].split(",")[1], "1234.5", 1), meta_text, "csv_sha256"),
        "not a number": (csv_text.replace(lines[10].split(",")[1], "abc", 1), meta_text, "is not a number"),
        "column gone": ("\n".join(",".join(r.split(",")[:-1]) for r in csv_text.splitlines()) + "\n", meta_text,
                        "missing column(s) T_hat"),
        "JSON cut": (csv_text, meta_text[:100], "C1.json: malformed JSON"),
        "JSON not a run": (csv_text, "[1, 2]\n", "C1.json: not a run's metadata"),
        "CSV empty": ("", meta_text, "C1.csv: empty"),
    }
    for name, (c, j, fragment) in broken.items():
        folder = tmp_path / name.replace(" ", "_")
        folder.mkdir()
        (folder / "C1.csv").write_text(c)
        (folder / "C1.json").write_text(j)
        out[name] = (folder, fragment)
    return out


def test_readers_say_what_is_wrong(tmp_path, c1_run, capsys):
    for name, (folder, fragment) in _broken_runs(c1_run, tmp_path).items():
        before = files(folder)
        with pytest.raises(ResultsFileError, match=None) as caught:
            RunResult.load(folder, "C1")
        assert fragment in str(caught.value) and "\n" not in str(caught.value), name
        for argv in (["figures", folder], ["figures", folder, "C1", "--animate"],
                     ["compare", "C1", "--reference", REFERENCE, "--run", folder]):
            code, err, _ = main(argv, capsys)
            assert_one_line(code, err, 2, fragment)
        assert files(folder) == before, name                 # no figure drawn from a broken run


def test_figures_check_every_run_before_drawing(tmp_path, c1_run, capsys):
    folder = tmp_path / "two"
    shutil.copytree(c1_run, folder)
    (folder / "C2.csv").write_text((folder / "C1.csv").read_text()[:-30])      # a second run, cut
    (folder / "C2.json").write_text((folder / "C1.json").read_text())
    before = files(folder)
    code, err, _ = main(["figures", folder], capsys)
    assert_one_line(code, err, 2, "C2.csv: data row 50")
    code, err, _ = main(["figures", folder, "../C1"], capsys)
    assert_one_line(code, err, 2, "run name: expected an identifier")
    assert files(folder) == before                        # not even C1's figures


def test_figures_of_a_missing_run(tmp_path, capsys):
    code, err, _ = main(["figures", tmp_path / "nowhere"], capsys)
    assert_one_line(code, err, 2, "no runs")
    code, err, _ = main(["figures", tmp_path, "C1"], capsys)
    assert_one_line(code, err, 2, "C1.csv: cannot read: No such file")


# ---- results: replacing, finiteness, stopped runs ---------------------------------------------------

def test_second_run_says_what_it_replaces(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["run", "C1", "--duration", "1", "--out", out], capsys)[0] == 0
    first = files(out)
    assert sorted(first) == ["C1.csv", "C1.json"]
    code, err, stdout = main(["run", "C1", "--duration", "2", "--out", out], capsys)
    assert code == 0 and len(err) == 1 and f"replaced {out / 'C1.json'}" in err[0] and "completed, t_end 0.98 s" in err[0]
    assert sorted(files(out)) == ["C1.csv", "C1.json"] and RunResult.load(out, "C1")["t"][-1] == pytest.approx(1.98)


@pytest.fixture
def nan_references(monkeypatch):
    """Every schedule's u_b reference NaN from t = 0.5 s on (no setting in range reaches a NaN now)."""
    real = references.Schedule.run

    def run(self, ts, *args, **kwargs):
        out = real(self, ts, *args, **kwargs)
        out["u_b_ref"] = np.where(np.asarray(ts) >= 0.5, np.nan, out["u_b_ref"])
        return out
    monkeypatch.setattr(references.Schedule, "run", run)


@pytest.mark.parametrize("engine", [[], ["--stepped"]])
def test_non_finite_references_stop_the_run(engine, tmp_path, capsys, nan_references):
    out = tmp_path / "out"
    code, err, _ = main(["run", "C1", "--duration", "2", "--out", out, "--quiet", *engine], capsys)
    assert_one_line(code, err, 3, "run stopped: non-finite u_b_ref")
    res = RunResult.load(out, "C1")                           # the rows before it are written, all finite
    assert not res.completed and res.status.startswith("non-finite u_b_ref = nan at t = ")
    assert len(res["t"]) >= 1 and all(np.all(np.isfinite(v)) for v in res.columns.values())
    assert res["t"][-1] < float(res.status.split("t = ")[1].split(" s")[0])


def test_montecarlo_exits_3_when_runs_stop(tmp_path, capsys, nan_references):
    scenario = tmp_path / "nan.toml"               # a scenario of its own: not a Monte Carlo context cached before
    scenario.write_text((config.FILES / "C1.toml").read_text())
    out = tmp_path / "mc"
    code, err, _ = main(["montecarlo", scenario, "--runs", "2", "--duration", "1", "--out", out, "--quiet"], capsys)
    assert_one_line(code, err, 3, "2 of 2 runs stopped")
    summary = json.loads((out / "montecarlo.json").read_text())
    assert summary["stopped"] == 2 and all(r["status"].startswith("non-finite") for r in summary["per_run"])


def test_dask_without_a_scheduler_fails_fast(tmp_path, capsys, monkeypatch):
    pytest.importorskip("dask.distributed")
    monkeypatch.setattr(cluster, "DASK_TIMEOUT", 1.0)
    t0 = time.perf_counter()
    code, err, _ = main(["montecarlo", "C1", "--runs", "2", "--duration", "1", "--dask", "tcp://127.0.0.1:1",
                         "--out", tmp_path / "mc", "--quiet"], capsys)
    assert time.perf_counter() - t0 < 15.0
    assert_one_line(code, err, 2, "--dask tcp://127.0.0.1:1: no Dask scheduler answered within 1 s")
    assert not (tmp_path / "mc").exists()


# ---- the API ----------------------------------------------------------------------------------------

API_BAD = [
    ({"duration": "x"}, "argument duration"), ({"duration": True}, "argument duration"),
    ({"duration": -1.0}, "argument duration"), ({"duration": float("nan")}, "argument duration"),
    ({"duration": 1e9}, "argument duration"), ({"seed": -1}, "argument seed"), ({"seed": 1.5}, "argument seed"),
    ({"seed": True}, "argument seed"), ({"seed": 10**400}, "argument seed"), ({"seed": "3"}, "argument seed"),
    ({"noise": "no"}, "argument noise"),
    ({"noise": 0}, "argument noise"), ({"set": "parameters.l=8"}, "set: expected a list"),
    ({"set": [3]}, "set: expected a list"), ({"engine": "fast"}, "argument engine"),
    ({"controller": 3, "engine": "stepped"}, "argument controller"), ({"progress": "bar"}, "argument progress"),
]


@pytest.mark.parametrize("kwargs, fragment", API_BAD, ids=[repr(k) for k, _ in API_BAD])
def test_api_bad_arguments(kwargs, fragment):
    with pytest.raises(TetheredUAVError) as caught:
        tu.run("C1", **kwargs)
    assert fragment in str(caught.value) and "\n" not in str(caught.value)


def test_api_bad_scenarios(tmp_path):
    for scenario, fragment in [(3, "scenario: expected a name"), ("", "scenario: expected a name"),
                               (tmp_path, "is a folder"), ("C9", "unknown scenario")]:
        with pytest.raises(TetheredUAVError, match=fragment):
            tu.run(scenario)


def test_api_numpy_seed_runs_and_saves(tmp_path):
    res = tu.run("C1", duration=1, seed=np.int64(3), noise=np.bool_(True).item())
    assert res.meta["seed"] == 3 and type(res.meta["seed"]) is int
    res.save(tmp_path)
    assert json.loads((tmp_path / "C1.json").read_text())["seed"] == 3


def test_api_overrides_apply_to_a_loaded_scenario():
    sc = tu.load_scenario("C1")
    with pytest.raises(TetheredUAVError, match="parameters.l"):
        tu.run(sc, set=["parameters.l=inf"])


def test_results_names_are_identifiers(tmp_path, c1_run):
    res = RunResult.load(c1_run, "C1")
    for bad in ("../x", "", ".hidden", "a/b"):
        res.meta["scenario"] = bad
        with pytest.raises(OutputError, match="scenario name"):
            res.save(tmp_path / "out")
    assert files(tmp_path) == {}


def test_one_documented_exception_type():
    assert issubclass(config.ConfigError, TetheredUAVError) and issubclass(ParameterError, TetheredUAVError)
    assert issubclass(ResultsFileError, TetheredUAVError) and issubclass(OutputError, TetheredUAVError)
    with pytest.raises(TetheredUAVError, match="spread of 'm_b'"):
        montecarlo.run("C1", 2, spreads={"m_b": ("normal", -1.0)}, duration=1)
    assert tu.TetheredUAVError is TetheredUAVError and issubclass(TetheredUAVError, ValueError)


def test_good_files_from_other_editors_pass(tmp_path, c1_run, capsys):
    """The checks reject only what is wrong: a reference with Windows line ends and a byte-order
    mark compares as the original, and so runs a scenario file saved that way."""
    ref = tmp_path / "ref.csv"
    ref.write_bytes(b"\xef\xbb\xbf" + REFERENCE.read_bytes().replace(b"\n", b"\r\n"))
    outs = []
    for reference in (REFERENCE, ref):
        code, err, stdout = main(["compare", "C1", "--reference", reference, "--run", c1_run], capsys)
        assert code == 0 and err == [] and "| first taut (s) | " in stdout
        outs.append(stdout)
    assert outs[0] == outs[1]
    scenario = tmp_path / "c1.toml"
    scenario.write_bytes(b"\xef\xbb\xbf" + (config.FILES / "C1.toml").read_bytes().replace(b"\n", b"\r\n"))
    assert config.load(scenario).data == config.load("C1").data


# ---- round two (issue 25): the ranges of every table ------------------------------------------------

def _numbers(kind, where: str = ""):
    """(dotted key, Number) of every number in a SCHEMA kind (pairs and filters included)."""
    if isinstance(kind, dict):
        for k, v in kind.items():
            yield from _numbers(v, f"{where}.{k}".lstrip("."))
    elif isinstance(kind, config.Number):
        yield where, kind
    elif isinstance(kind, tuple):
        yield where, kind[1]


NUMBER_KEYS = [(k, n) for k, n in _numbers(config.SCHEMA) if k not in ("duration", "seed")]
PATH_KIND = {k: kind for kind, keys in config.PATH_KEYS.items() for k in keys}


def _assign(key: str, value: str) -> list[str]:
    """--set assignments of value to key (a [path] key with its kind, a pair's both values)."""
    table, _, last = key.partition(".")
    text = f"[{value}, 0]" if key in ("path.start", "path.center", "environment.wind") else value
    if table == "path":
        kind = PATH_KIND.get(last, "waypoints")
        extra = ", points = [[0, 0], [10, 0]]" if kind == "waypoints" and last != "points" else ""
        return [f'path = {{kind = "{kind}"{extra}, {last} = {text}}}']
    return [f"{key}={text}"]


def test_every_number_has_a_range_with_a_reason():
    assert len(NUMBER_KEYS) > 100
    for key, n in NUMBER_KEYS:
        assert n.why and n.hi < np.inf and n.lo > -np.inf, key          # both bounds, and why
        assert n.off == "" or n.describe().endswith(f"or inf ({n.off})"), key


@pytest.mark.parametrize("value", ["inf", "-inf", "nan", "1e300", "-1e300", '"5"', "true"])
def test_every_number_refuses_what_is_out_of_range(value):
    for key, n in NUMBER_KEYS:
        if value == "inf" and n.off:
            continue
        with pytest.raises(config.ConfigError) as caught:
            config.load("C1", _assign(key, value))
        assert f"{key}: expected" in str(caught.value) and f"({n.why})" in str(caught.value), (key, caught.value)


def test_inf_means_off_where_it_is_allowed():
    off = {k for k, n in NUMBER_KEYS if n.off}
    assert off == {"controller.du_max", "controller.windup_band"}
    sc = config.load("C1", ["controller.du_max=inf", "controller.windup_band=inf"])
    assert sc.settings["controller"]["du_max"] == np.inf
    assert "no rate limit" in ranges.RANGES["controller.du_max"].describe()


ROUND_TWO_RANGES = [
    ("controller.rate_hz=inf", "controller.rate_hz: expected a finite number of Hz in [10, 500], got inf"),
    ("controller.rate_hz=0.001", "controller.rate_hz"), ("controller.rate_hz=0", "controller.rate_hz"),
    ("controller.rate_hz=300", "controller.rate_hz: expected"), ("controller.blend_time=0", "controller.blend_time"),
    ("controller.tau_z=0", "controller.tau_z"), ("controller.du_max=0", "controller.du_max"),
    ("sensors.bias_fraction=1", "sensors.bias_fraction"), ("nmpc.N=100000", "nmpc.N: expected an integer in [2, 100]"),
    ("nmpc.substeps=1000", "nmpc.substeps"), ("nmpc.horizon=1e300", "nmpc.horizon"),
    ('path={kind="circle", turns=1e9}', "path.turns"), ('path={kind="lawnmower", legs=100000}', "path.legs"),
    ('path={kind="waypoints", points=[[0, 0], [0, 0]]}', "path.points[1]: the same point as path.points[0]"),
    ('path={kind="waypoints", points=[[0, 0], [5, 5], [5, 5]]}', "path.points[2]: the same point"),
    ('path={kind="circle", points=[[0, 0], [5, 5]]}', "path.points does not apply to a circle path"),
    ('path={kind="waypoints", radius=5}', "path.radius does not apply to a waypoints path"),
    ('path={kind="waypoints"}', "path.points: missing"), ('path={kind="spiral"}', "path.kind 'spiral' is unknown"),
    ("parameters.l=1e300", "parameters.l: expected a finite number of m in (0, 100]"),
    ("plant.l=1e300", "plant.l"), ("parameters.m_u=1e6", "parameters.m_u"),
    ("schedule.u_b_setpoint=1e300", "schedule.u_b_setpoint: expected a finite number of m/s in [0, 10]"),
    ("schedule.t_couple=-1", "schedule.t_couple"), ("schedule.u_filter=[3,1e9]", "schedule.u_filter omega_n"),
    ("environment.current_speed=1e300", "environment.current_speed"), ("environment.wind=[0, 1e300]", "environment.wind"),
    ("environment.waves=[{A=1e300,T=5,psi=0,sigma=0}]", "environment.waves[0].A"),
]


@pytest.mark.parametrize("assignment, fragment", ROUND_TWO_RANGES, ids=[s for s, _ in ROUND_TWO_RANGES])
def test_round_two_ranges_on_the_command_line(assignment, fragment, tmp_path, capsys):
    out = tmp_path / "out"
    code, err, stdout = main(["run", "C1", "--duration", "1", "--out", out, "--set", assignment], capsys)
    assert_one_line(code, err, 2, fragment)
    assert not out.exists() and stdout == ""


def test_model_md_lists_the_ranges():
    text = (Path(__file__).resolve().parents[1] / "MODEL.md").read_text()
    assert "## Ranges of the settings" in text and ranges.markdown() in text


def test_the_schedule_follows_the_plants_tether():
    """--set plant.l (or a preset's plant.l) moves the approach and the pull as parameters.l does."""
    for assignment in ("plant.l=20", "parameters.l=20"):
        sc = config.load("C1", [assignment])
        assert (sc.schedule.r_approach, sc.schedule.r_pull) == (pytest.approx(19.7), 20.0), assignment
    with pytest.raises(config.ConfigError, match="--set parameters.l: the plant takes plant.l = 20"):
        config.load("C1", ["plant.l=20", "parameters.l=12"])          # parameters.l would be ignored
    assert config.load("C1", ["plant.l=20", "schedule.r_pull=18"]).schedule.r_pull == 18.0    # unless set


# ---- round two: settings that were ignored ----------------------------------------------------------

IGNORED = [
    (["run", "C1", "--preset", "authors", "--set", "preset=paper"], "--set preset: --preset sets it too"),
    (["run", "C1", "--system", "S1", "--set", "system=S2"], "--set system: --system sets it too"),
    (["run", "C1", "--strict", "--set", "strict=false"], "--set strict: --strict sets it too"),
    (["run", "C1", "--controller", "nmpc", "--set", "control=dsvcs"], "--set control: --controller sets it too"),
    (["run", "C1", "--set", "parameters.l=8", "--set", "parameters.l=9"], "--set parameters.l: given twice"),
    (["run", "C1", "--preset", "authors", "--set", "parameters.b33=30"],
     "--set parameters.b33: the plant takes plant.b33 = 25.5254"),
    (["montecarlo", "C1", "--runs", "2", "--spread", "l=normal:0.01", "--spread", "l=uniform:6:7"],
     "--spread l: given twice"),
    (["montecarlo", "C1", "--runs", "2", "--spread", "wet=uniform:0:1"], "spread of 'wet': no such parameter"),
    (["run", "C1", "--config", ""], "run: argument --config: expected a value, got ''"),
    (["run", "C1", "--out", ""], "run: argument --out: expected a value"),
    (["run", "C1", "--set", ""], "run: argument --set: expected a value"),
    (["montecarlo", "C1", "--runs", "2", "--preset", ""], "montecarlo: argument --preset: expected a value"),
    (["montecarlo", "C1", "--runs", "2", "--dask", ""], "montecarlo: argument --dask: expected a value"),
    (["compare", "C1", "--reference", ""], "compare: argument --reference: expected a value"),
    (["compare", "C1", "--write", ""], "compare: argument --write: expected a value"),
    (["figures", ""], "figures: argument run: expected a value"),
    (["run", "C1", "--seed", "3", "--set", "seed=4"], "--set seed: --seed sets it too"),
    (["run", "C1", "--duration", "3", "--set", "duration=4"], "--set duration: --duration sets it too"),
    (["run", "C1", "--no-noise", "--set", "noise=true"], "--set noise: --no-noise sets it too"),
    (["run", "C1", "--set", "nmpc.N=20"], "--set nmpc.N: the NMPC does not run (control = 'dsvcs'"),
    (["run", "C1", "--set", "nmpc.weights.u_b=2"], "--set nmpc.weights.u_b: the NMPC does not run"),
    (["compare", "C1", "--run", "RUN", "--run", "RUN"], "labelled 'c1"),
    (["compare", "C1", "--run", "RUN", "--append"], "compare --append: appends to the --write file"),
    (["compare", "../C1", "--run", "RUN"], "compare SCENARIO: expected an identifier"),
    (["figures", "RUN", "--clip", "0", "1"], "figures --clip: applies to the animation only"),
    (["figures", "RUN", "--fps", "5"], "figures --fps: applies to the animation only"),
    (["figures", "RUN", "--speedup", "2"], "figures --speedup: applies to the animation only"),
    (["trim", "--u-b", "3", "--alpha", "45", "--set", "parameters.l=1e300"], "parameters.l: expected a finite number"),
    (["trim", "--u-b", "1e300", "--alpha", "45"], "argument --u-b: expected a finite number of m/s in [0, 10]"),
    (["trim", "--u-b", "3", "--alpha", "90"], "argument --alpha: expected a finite number of deg in (0, 90)"),
    (["trim", "--u-b", "3", "--alpha", "45", "--current", "1e300", "0"], "trim --current speed: expected"),
    (["figures", "RUN", "--animate", "--speedup", "1e300"], "argument --speedup: expected a finite number in (0, 1000]"),
    (["run", "C1", "--no-noise", "--set", "sensors.bias_fraction=0.2"],
     "sensors.bias_fraction: the sensor errors are off (noise = false, or --no-noise)"),
    (["run", "C1", "--set", "noise=false", "--set", "sensors.model=authors_chain"], "sensors.model: the sensor errors are off"),
    (["run", "C1", "--set", "schedule.r_pull=7.5"], "schedule.r_pull = 7.5 m is longer than the tether (l = 7 m)"),
    (["run", "C1", "--set", "plant.l=3"], "schedule.r_hover = 3.5 m is longer than the tether (l = 3 m)"),
]


@pytest.mark.parametrize("argv, fragment", IGNORED, ids=[" ".join(a) for a, _ in IGNORED])
def test_settings_that_would_be_ignored_are_refused(argv, fragment, tmp_path, c1_run, capsys):
    out, before = tmp_path / "out", files(c1_run)
    argv = [c1_run if a == "RUN" else a for a in argv]
    code, err, stdout = main([*argv, "--out", out] if argv[0] in ("run", "montecarlo") and "--out" not in argv
                             else argv, capsys)
    assert_one_line(code, err, 2, fragment)
    assert not out.exists() and stdout == "" and files(c1_run) == before


def test_a_config_files_parameters_hidden_by_the_presets_plant_are_refused(tmp_path, capsys):
    """``--config F`` with ``[parameters] b33`` under a preset whose plant table sets b33: refused, naming the
    file; the same value as the preset's, or a key the preset leaves alone, runs."""
    cfg = tmp_path / "mine.toml"
    cfg.write_text("[parameters]\nb33 = 30.0\n")
    code, err, _ = main(["run", "C1", "--preset", "authors", "--config", cfg, "--out", tmp_path / "o"], capsys)
    assert_one_line(code, err, 2, f"{cfg}: parameters.b33: the plant takes plant.b33 = 25.5254")
    assert not (tmp_path / "o").exists()
    cfg.write_text("[parameters]\nm_u = 5.1\n")
    assert config.load("C1", extra=config.read(cfg), extra_source=str(cfg)).params["m_u"] == 5.1


@pytest.mark.parametrize("kwargs, fragment", [
    ({"preset": ""}, "unknown preset ''"), ({"engine": ""}, "argument engine: unknown engine ''"),
    ({"preset": "paper", "set": ["preset='authors'"]}, "argument preset: 'paper' and set=['preset=...']"),
    ({"set": ["seed=1", "seed=2"]}, "--set seed: given twice"),
    ({"seed": 3, "set": ["seed=4"]}, "argument seed: 3 and set=['seed=...'] both set it"),
    ({"noise": False, "set": ["noise=true"]}, "argument noise: False and set=['noise=...']"),
    ({"duration": 2, "set": ["duration=3"]}, "argument duration: 2 and set=['duration=...']"),
])
def test_api_settings_that_would_be_ignored(kwargs, fragment):
    with pytest.raises(TetheredUAVError) as caught:
        tu.run("C1", **{"duration": 1, **kwargs})
    assert fragment in str(caught.value)
    with pytest.raises(TetheredUAVError, match="argument dask"):
        montecarlo.run("C1", 2, dask="", duration=1)


def test_montecarlo_checks_every_draw_before_the_first_run(tmp_path, capsys, monkeypatch):
    """m_b drawn in [40, 55] kg: a draw over the 50 kg the hull displaces is named by its run and seed
    before any batch runs."""
    monkeypatch.setattr(montecarlo, "run_batch", lambda batch: pytest.fail("a batch ran"))
    runs, seeds = 64, montecarlo.run_seeds(0, 64)
    spreads = {"m_b": ("uniform", 40.0, 55.0)}
    bad = next(i for i, s in enumerate(seeds) if montecarlo.draw_params(spreads, {"m_b": 12.5}, s)["m_b"] >= 50)
    out = tmp_path / "mc"
    code, err, _ = main(["montecarlo", "C1", "--runs", runs, "--duration", "1", "--spread", "m_b=uniform:40:55",
                         "--out", out], capsys)
    assert_one_line(code, err, 2, f"C1.toml: run {bad} (seed {seeds[bad]}): drawn parameter m_b = ", "violates m_b <")
    code, err, _ = main(["montecarlo", "C1", "--runs", runs, "--duration", "1", "--spread", "l=uniform:90:110",
                         "--out", out], capsys)
    assert_one_line(code, err, 2, "drawn parameters.l: expected a finite number of m in (0, 100]", "(seed ")
    assert not out.exists()


def test_montecarlo_draws_reach_the_plant_under_a_preset():
    """A spread of b33, which the authors preset's plant table fixes, is drawn into the plant."""
    mc = montecarlo.run(config.load("C1", ["preset='authors'"]), 2, spreads={"b33": ("uniform", 10.0, 11.0)},
                        duration=0.2)
    assert all(10 <= p["b33"] <= 11 for p in mc.params)
    ctx = montecarlo._context(json.dumps(config.load("C1", ["preset='authors'"]).data, sort_keys=True), "C1.toml", 0.2)
    run = montecarlo._setup(ctx, mc.seeds[0], mc.params[0])
    assert run.plant.params["b33"] == mc.params[0]["b33"]


# ---- round two: readers ----------------------------------------------------------------------------------

WRONG_TYPES = [("t_end", "abc", 't_end = "abc" is not a number of seconds'), ("rows", "50", 'rows = "50" is not'),
               ("rows", True, "rows = true is not a count"), ("status", 3, "status = 3 is not a string"),
               ("scenario", ["C1"], 'scenario = ["C1"] is not a string'),
               ("csv_sha256", 5, "csv_sha256 = 5 is not a SHA-256"),
               ("parameters", {"l": "7"}, 'parameters = {"l": "7"} is not a table of numbers'),
               ("excursions", [], "excursions = [] is not a table"), ("warnings", "x", 'warnings = "x" is not a list'),
               ("scenario_file", 3, "scenario_file = 3 is not a table")]


@pytest.mark.parametrize("key, value, fragment", WRONG_TYPES, ids=[f"{k}={v!r}" for k, v, _ in WRONG_TYPES])
def test_a_results_json_with_a_wrong_type_is_one_line(key, value, fragment, tmp_path, c1_run, capsys):
    folder = tmp_path / "run"
    shutil.copytree(c1_run, folder)
    meta = json.loads((folder / "C1.json").read_text())
    (folder / "C1.json").write_text(json.dumps({**meta, key: value}))
    before = files(folder)
    for argv in (["figures", folder], ["compare", "C1", "--run", folder], ["figures", folder, "--animate"]):
        code, err, _ = main(argv, capsys)
        assert_one_line(code, err, 2, f"{folder / 'C1.json'}: {fragment}")
    assert files(folder) == before


def test_a_results_json_of_another_scenario_is_noticed(tmp_path, c1_run, capsys):
    folder = tmp_path / "run"
    shutil.copytree(c1_run, folder)
    for ext in ("csv", "json"):                      # C1's run under C2's name
        (folder / f"C1.{ext}").rename(folder / f"C2.{ext}")
    for argv in (["figures", folder], ["compare", "C2", "--run", folder]):
        code, err, _ = main(argv, capsys)
        assert_one_line(code, err, 2, f"{folder / 'C2.json'}: records the run of scenario 'C1', not 'C2'")
    code, err, _ = main(["compare", "C1", "--run", folder], capsys)          # compare's scenario: not there
    assert_one_line(code, err, 2, f"compare C1: no run of C1 in {folder}")
    code, err, _ = main(["figures", folder, "--animate"], capsys)
    assert_one_line(code, err, 2, "records the run of scenario 'C1'")


def test_a_json_whose_scenario_file_is_out_of_range_names_the_file(tmp_path, c1_run, capsys):
    folder = tmp_path / "run"
    shutil.copytree(c1_run, folder)
    meta = json.loads((folder / "C1.json").read_text())
    meta["scenario_file"]["parameters"] = {"l": 1e300}
    (folder / "C1.json").write_text(json.dumps(meta))
    before = files(folder)
    code, err, _ = main(["figures", folder, "--animate"], capsys)
    assert_one_line(code, err, 2, f"{folder / 'C1.json'}: its scenario or parameters do not make a plant",
                    "parameters.l")
    assert files(folder) == before                         # found before any figure is drawn


@pytest.mark.parametrize("argv", [["list"], ["compare", "C1", "--run", "RUN", "--write", "OUT/F.md"]],
                         ids=["list", "compare --write"])
def test_a_closed_pipe_ends_quietly_and_the_files_are_written(argv, tmp_path, c1_run):
    """``list | head -1``: the reader is gone before the first line; exit 0, nothing on stderr."""
    import subprocess
    import sys
    read, write = os.pipe()
    os.close(read)
    argv = [str(a).replace("RUN", str(c1_run)).replace("OUT", str(tmp_path)) for a in argv]
    proc = subprocess.run([sys.executable, "-c", "import sys; from tethered_uav import cli; sys.exit(cli.main())",
                           *argv], stdout=write, stderr=subprocess.PIPE, text=True, timeout=300)
    os.close(write)
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
    if "--write" in argv:
        assert (tmp_path / "F.md").read_text().startswith("# Fidelity: C1")
        assert (tmp_path / "docs" / "C1_compare.png").is_file()


def _stderr_that_fails(kind: str):
    """A stderr for a child: its reader gone (a pipe closed at the other end), a full device, or closed."""
    if kind == "closed":
        return None
    if kind == "full":
        return open("/dev/full", "w")
    read, write = os.pipe()
    os.close(read)
    return os.fdopen(write, "w")


@pytest.mark.parametrize("kind", ["broken pipe", "full", "closed"])
def test_a_stderr_that_cannot_be_written_loses_neither_the_results_nor_the_exit_code(kind, tmp_path):
    """``run C1 2>&1 | head -1``, ``2>/dev/full``, ``2>&-``: the run's files are written and it exits 0; a bad
    scenario still exits 2 (it had exited 1, or written nothing with a closed stderr)."""
    import subprocess
    import sys
    code = "import sys; from tethered_uav import cli; sys.exit(cli.main())"
    for argv, rc in ((["run", "C1", "--duration", "1", "--out", str(tmp_path)], 0), (["run", "NOPE"], 2)):
        err = _stderr_that_fails(kind)
        closes = {"pass_fds": ()} if err else {"preexec_fn": lambda: os.close(2)}
        proc = subprocess.run([sys.executable, "-c", code, *argv], stdout=subprocess.PIPE, text=True, timeout=300,
                              stderr=err, **closes)
        if err:
            err.close()
        assert proc.returncode == rc, (argv, proc.stdout)
    assert (tmp_path / "C1.csv").is_file() and json.loads((tmp_path / "C1.json").read_text())["status"] == "completed"


# ---- round two: the plug-in controller API ---------------------------------------------------------

class Hover:
    """Thrust at the UAV's weight, no torques (every 20 ms)."""
    dt = 0.02

    def __init__(self, plant, sc):
        self.u = np.array([plant.params["m_u"] * plant.params["g"], 0.0, 0.0, 0.0])

    def __call__(self, t, x, taut):
        return self.u


def _variant(name: str, **attrs) -> type:
    return type(name, (Hover,), attrs)


BAD_CONTROLLERS = [
    (_variant("ZeroDt", dt=0.0), "controller ZeroDt: dt = 0.0: expected its period in seconds"),
    (_variant("NegativeDt", dt=-0.02), "controller NegativeDt: dt = -0.02"),
    (_variant("TextDt", dt="0.02"), "controller TextDt: dt = '0.02'"),
    (_variant("NanDt", dt=float("nan")), "controller NanDt: dt = nan"), (_variant("BoolDt", dt=True), "BoolDt: dt = True"),
    (_variant("OffGrid", dt=0.003), "controller OffGrid: dt = 0.003: expected its period in seconds, a whole number"),
    (_variant("Slow", dt=5.0), "controller Slow: dt = 5.0"), (_variant("NoDt", dt=None), "controller NoDt: dt = None"),
    (_variant("Short", __call__=lambda self, t, x, taut: [1.0, 0.0]), "controller Short: returned shape (2,) at t = 0"),
    (_variant("Matrix", __call__=lambda self, t, x, taut: np.zeros((4, 1))), "controller Matrix: returned shape (4, 1)"),
    (_variant("Words", __call__=lambda self, t, x, taut: ["a", "b", "c", "d"]), "controller Words: returned ['a'"),
    (_variant("Nothing", __call__=lambda self, t, x, taut: None), "controller Nothing: returned shape ()"),
    (_variant("BadReport", report=lambda self, n: {"u_b_reff": np.zeros(n)}), "BadReport: report(50) has the unknown"),
    (_variant("ShortReport", report=lambda self, n: {"u_b_ref": [1.0]}), "ShortReport: report(50) column 'u_b_ref'"),
    (_variant("ListReport", report=lambda self, n: [1]), "ListReport: report(50) returned list"),
    (_variant("NotMethod", report=3), "controller NotMethod: report = 3 is not a method"),
    (lambda plant, sc: None, "controller <lambda>: built NoneType, which is not callable"),
    (lambda plant: Hover(plant, None), "controller <lambda>: cannot be built as controller(plant, sc)"),
]


@pytest.mark.parametrize("factory, fragment", BAD_CONTROLLERS, ids=[f for _, f in BAD_CONTROLLERS])
def test_a_bad_plug_in_controller_is_named(factory, fragment):
    with pytest.raises(TetheredUAVError) as caught:
        tu.run("C1", duration=1, controller=factory)
    assert fragment in str(caught.value) and "\n" not in str(caught.value)


def test_a_good_plug_in_controller_runs_at_its_rate():
    for dt, rows in ((0.02, 50), (0.002, 50), (0.1, 10)):
        res = tu.run("C1", duration=1, controller=_variant("Rate", dt=dt))
        assert res.completed and len(res["t"]) == rows and res["t"][1] == pytest.approx(max(dt, 0.02))


# ---- round two: "completed" that is not ------------------------------------------------------------------

@pytest.mark.parametrize("sets, duration, fragment", [
    (["schedule.r_pull=5"], 16, "never coupled: the tether was not taut once after the pull began at t = 10 s"),
    (["schedule.u_b_setpoint=9", "schedule.t_azimuth=12"], 30, "thrust pinned at its limit u1_max = 108 N for "),
], ids=["never coupled", "thrust pinned"])
def test_a_lost_tow_is_named_on_the_command_line_and_in_the_json(sets, duration, fragment, tmp_path, capsys):
    out = tmp_path / "out"
    code, err, _ = main(["run", "C1", "--duration", duration, "--out", out, "--quiet",
                         *[a for s in sets for a in ("--set", s)]], capsys)
    assert_one_line(code, err, 0, f"tethered-uav: warning: C1: {fragment}")
    res = RunResult.load(out, "C1")
    assert res.completed and len(res.meta["warnings"]) == 1 and fragment in res.meta["warnings"][0]
    assert (res.meta["thrust_at_limit_s"] >= 2.0) == ("pinned" in fragment)


def test_a_tow_as_planned_has_no_warnings_and_a_lost_one_is_named():
    res = tu.run("C1", duration=20)
    assert res.meta["warnings"] == [] and 0 <= res.meta["thrust_at_limit_s"] < 0.5
    cols = dict(res.columns)
    cols["coupled"] = np.where(cols["t"] > 13.0, 0.0, cols["coupled"])         # the tether slack from 13 s on
    found = outcome.warnings(cols, 10.0, 108.0)
    assert len(found) == 1 and found[0].startswith("tow lost: the tether slack from t = 1")


def test_montecarlo_records_each_runs_warnings(tmp_path, capsys):
    scenario = tmp_path / "short_pull.toml"
    scenario.write_text((config.FILES / "C1.toml").read_text().replace("[schedule]", "[schedule]\nr_pull = 5.0"))
    out = tmp_path / "mc"
    code, err, _ = main(["montecarlo", scenario, "--runs", "2", "--duration", "16", "--out", out, "--quiet"], capsys)
    assert_one_line(code, err, 0, "warning: 2 of 2 completed runs have warnings, e.g. never coupled")
    summary = json.loads((out / "montecarlo.json").read_text())
    assert summary["warned"] == 2 and all(r["warnings"][0].startswith("never coupled") for r in summary["per_run"])


def test_the_nmpc_prediction_step_has_a_range(tmp_path, capsys):
    code, err, _ = main(["run", "C2", "--controller", "nmpc", "--duration", "0.5", "--out", tmp_path / "out",
                         "--set", "nmpc.horizon=20", "--set", "nmpc.N=2", "--set", "nmpc.substeps=1"], capsys)
    assert_one_line(code, err, 2, "nmpc.horizon / (nmpc.N * nmpc.substeps) = 10 s: the prediction's RK4 step")
    assert not (tmp_path / "out").exists()


def test_an_interrupted_montecarlo_keeps_the_runs_done(tmp_path, capsys, monkeypatch):
    """Ctrl-C after the first batch (of eight runs, a lane group): exit 130, montecarlo.json with those eight runs."""
    real, calls = montecarlo.run_batch, []

    def run_batch(batch):
        calls.append(batch)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(batch)
    monkeypatch.setattr(montecarlo, "run_batch", run_batch)
    out = tmp_path / "mc"
    code, err, _ = main(["montecarlo", "C1", "--runs", "16", "--duration", "0.5", "--out", out, "--quiet"], capsys)
    assert code == 130 and err == ["tethered-uav: interrupted"]
    summary = json.loads((out / "montecarlo.json").read_text())
    assert summary["interrupted"] and summary["runs"] == 8 and summary["runs_requested"] == 16
    assert [r["seed"] for r in summary["per_run"]] == montecarlo.run_seeds(0, 8) and (out / "montecarlo.png").is_file()
